# The end of the approach (issue 31): the defaults (stop at the nearest reachable cell within
# nav.evidence.reach_stop_m, facing the target, the approach measured to the goal's side of its
# cluster) against the paper's literal stop rule (all three off), on the same episodes. The core
# grid turns each off alone. Run with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/approach.yaml --episodes 100 --set run.workers=2
# and on the bigger houses with --config configs/sets/hm3d-sized.yaml --set sim.width=160 --set sim.height=120.
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: the paper's stop rule (no approach rules), group: approach, set: {nav.evidence.reach_stop_m: 0.0, nav.evidence.look_at_target: false, nav.evidence.approach_points: all}}
