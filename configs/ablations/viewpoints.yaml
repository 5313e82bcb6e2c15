# Where G's viewpoints along the path are counted from: back from the frontier end (the default,
# so that a path's viewpoints stay put as the agent moves and their rays are reused) or forward
# from the agent. Run at the paper's 640x480 with
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/viewpoints.yaml --episodes 100
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: viewpoints counted from the agent, group: selection rules, set: {nav.explore.viewpoint_anchor: agent}}
