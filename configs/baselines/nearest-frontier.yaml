# CoW-style geometric exploration (Gadre et al., CVPR 2023): drive to the nearest frontier by path
# length, ignore the value map, run the detector every frame and stop at the first detection.
sim:
  type: procedural
encoder:
  type: oracle
detector:
  type: oracle
nav:
  gate:
    enabled: false
  evidence:
    fusion: none
    use_confuser: false
    use_miss: false
  explore:
    selection: nearest
    use_semantic: false
run:
  episodes: 100
  seed: 0
