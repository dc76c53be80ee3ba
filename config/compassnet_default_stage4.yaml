# The shipped default's last stage (checkpoints/compassnet): the third stage's network
# (config/compassnet_default_stage3.yaml, run to runs/default3) trained 1200 more steps on a fresh draw of the
# mixed benchmark whose flat procedural training objects are thickened and bowed as real cutlery, pliers and
# wrenches lie on a table (data/mixed_jit14: 4000 compositions, seed 14, --shape-jitter 0.25 --flat-bend 0.1,
# the same real training meshes). Why: fitted on procedural objects alone, the shape-profile prior named the
# real training objects' categories 65% of the time from this draw against 54% from data/mixed_jit13
# (benchmarks/bench_shape_prior.py). docs/compassnet.md has the commands.
base: compassnet_default.yaml
train:
  init_from: runs/default3/final
