"""Top-down maps, frame renderings and episode recordings."""
