# A Unitree Go2 + RealSense D455 behind `aecnav robot bridge` (docs/robot.md), with the paper's
# perception: C-RADIOv4 (siglip2-g + sam3 adaptors) and SAM3 on the shared features.
#   aecnav robot go2 --trust-remote-code --target "coffee machine" --url ws://192.168.123.18:8765 --token ...
robot:
  type: go2
  url: ws://127.0.0.1:8765
encoder:
  type: c-radio-v4
detector:
  type: sam3
nav:
  map:
    camera_height: 0.40        # the D455's optical centre over the floor on your mount, metres (measure it)
  explore:
    ray_fov_deg: 86.0          # D455 colour HFOV at 640x480 is a little under its 90 deg spec; measure yours
run:
  seed: 0
