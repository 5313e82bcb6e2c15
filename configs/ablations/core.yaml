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
