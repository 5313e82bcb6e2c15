# VLFM (Yokoyama et al., ICRA 2024) as a config of the AECNav loop: frontiers chosen by the value
# map alone (no information gain, no path cost), the detector on every frame, and a first-detection
# stop (go to the nearest target point cloud as soon as a detection clears tau_det; no belief).
# Perception here is the embedded oracle; VLFM's own is BLIP-2 + YOLOv7/GroundingDINO + MobileSAM
# (encoder blip2, detector yolo-mobilesam: see configs/ablations/paper-perception.yaml).
sim:
  type: procedural
encoder:
  type: oracle
detector:
  type: oracle
nav:
  gate:
    enabled: false        # VLFM runs its detectors every step
  evidence:
    fusion: none          # first-detection threshold stop
    use_confuser: false
    use_miss: false
  explore:
    selection: utility
    use_semantic: true    # U(f) = S(f): the value map's best value at the frontier
    lambda_info: 0.0
    lambda_dist: 0.0
run:
  episodes: 100
  seed: 0
