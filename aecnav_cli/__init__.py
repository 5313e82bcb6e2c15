"""AECNav: zero-shot, open-vocabulary object-goal navigation with active evidence consolidation.

The package, by room:

- ``kinds``, ``hookspecs``, ``errors``, ``checker``, ``trust``: what a plugin author imports (the data
  types and backend contracts, the one hook, the errors to raise, the conformance checks, the
  remote-code guard); these module paths are kept stable for third-party plugins.
- ``commands/``: the command line (``aecnav``), thin: parse, load the config, call the rooms below.
- ``config/``: the typed run config (``RunConfig``, ``load_config``), targets by name, the default config.
- ``registry/``: the plugin system: entry-point loading, lazy factories, isolation of broken plugins.
- ``episode/``: the episode loop that every driver uses (benchmark, recorder, rerun view, robot),
  with the observers it calls.
- ``bench/``: runs of many episodes: executors, results folders, summaries, ablations, reports.
- ``nav/``: the method itself, independent of any backend.
- ``viz/``: frames, recordings and views: observers of the loop, which never drive it.
- ``datasets/``: ObjectNav episode files; ``files/``: YAML read with limits, files written whole.
"""

__version__ = "0.1.0"
