# The world's renderer: the OpenGL rasteriser (sim.renderer: raster, the default since issue 32)
# against the open3d ray caster it replaced, on the same episodes. The frames differ at a few edge
# pixels (tests/sims/test_renderers_agree.py), which moves some episodes; the table says by how much.
# The third row casts every pixel (the ray caster's default casts every other one and fills in
# between). Run it on a second run.seed too: a change this small flips about one episode in ten
# either way, so one seed's difference can reach +7 by chance (benchmarks/reference/README.md).
#   aecnav ablate --config configs/default.yaml --grid configs/ablations/renderer.yaml --episodes 100 --set run.workers=2 --set sim.width=160 --set sim.height=120
# and on the bigger houses with --config configs/sets/hm3d-sized.yaml.
base: AECNav (full)
bootstrap_samples: 2000
variants:
  - {name: ray caster (sim.renderer raycast), group: renderer, set: {sim.renderer: raycast}}
  - {name: ray caster every pixel (adaptive_rays false), group: renderer, set: {sim.renderer: raycast, sim.adaptive_rays: false}}
