# The shipped default's last stage (checkpoints/compassnet): the perceived-view fine-tune of
# config/compassnet_default.yaml (run first, to runs/default) trained 1200 more steps on a fresh and larger
# draw of the mixed benchmark (data/mixed_jit13: 4000 compositions, seed 13, --shape-jitter 0.25, the same
# real training meshes). More compositions rather than more passes over the same 1400: the 1200-step run had
# seen each training composition about seven times. docs/compassnet.md has the commands.
base: compassnet_default.yaml
train:
  init_from: runs/default/final
