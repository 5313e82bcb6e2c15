# The full method against each of its ablations on the embedded world (the comparison of the
# paper's Tables IV and V that the embedded benchmark can make), plus exploration without the
# semantic prior. Run with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/core.yaml --episodes 100
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: w/o evidence consolidation, group: Table IV, set: {nav.evidence.fusion: none}}
  - {name: average fusion (ApexNav), group: Table IV, set: {nav.evidence.fusion: average}}
  - {name: w/o active acquisition, group: Table IV, set: {nav.explore.lambda_info: 0.0, nav.explore.lambda_dist: 0.0}}
  - {name: goal only, group: Table V, set: {nav.evidence.use_confuser: false, nav.evidence.use_miss: false}}
  - {name: w/o semantic prior, group: exploration, set: {nav.explore.use_semantic: false}}
  # the paper's literal S (the default reads the median and floors the range)
  - {name: "paper's S (max readout, min-max)", group: selection rules, set: {nav.explore.semantic_readout: max, nav.explore.semantic_norm: minmax}}
  # the selection rules that are not in the paper, each turned off once
  - {name: w/o hysteresis, group: selection rules, set: {nav.explore.switch_margin: 0.0, nav.explore.switch_calls: 1}}
  - {name: w/o patience, group: selection rules, set: {nav.explore.patience_calls: 0}}
  - {name: w/o standing-on-it blacklist, group: selection rules, set: {nav.explore.blacklist_reached: false}}
  - {name: keep G = 0 frontiers, group: selection rules, set: {nav.explore.drop_zero_gain: false}}
  - {name: w/o small-pocket filter, group: selection rules, set: {nav.explore.min_pocket_area: 0.0}}
  - {name: w/o segment splitting, group: selection rules, set: {nav.explore.segment_radius: 100.0}}
  # G's viewpoints every 0.75 m counted forward from the agent (the default counts them back from the frontier end)
  - {name: viewpoints counted from the agent, group: selection rules, set: {nav.explore.viewpoint_anchor: agent}}
  # the end of the approach (issue 31): stopping at the nearest reachable cell and facing the cluster, each turned off once
  - {name: w/o stop at the nearest reachable cell, group: approach, set: {nav.evidence.reach_stop_m: 0.0}}
  - {name: w/o facing the target, group: approach, set: {nav.evidence.look_at_target: false}}
  - {name: approach any point of the cluster, group: approach, set: {nav.evidence.approach_points: all}}
