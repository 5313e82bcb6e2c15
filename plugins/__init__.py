"""Built-in AECNav backends, installed as ``aecnav_plugins``.

Each sub-package registers itself through the ``aecnav`` entry-point group, exactly as a
third-party plugin does; registration imports nothing heavy.
"""
