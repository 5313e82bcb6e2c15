"""The episode loop, in a room of its own: one episode from reset to STOP or the budget, scored.

The benchmark (``bench/``), the recorder (:mod:`aecnav_cli.episode.record`), the rerun view and the
robot command all drive episodes through :class:`aecnav_cli.episode.runner.EpisodeRunner`;
recordings and views are observers it calls after every step, and never drive it.
"""
