"""AECNav: zero-shot, open-vocabulary object-goal navigation with active evidence consolidation."""

__version__ = "0.1.0"
