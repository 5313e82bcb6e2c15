"""The AECNav method (paper Sec. III), independent of any backend."""
