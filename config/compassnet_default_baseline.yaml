# The global-fusion baseline of the default's comparison table: the default recipe's data, views, written
# intents and heads (intent matching included), but PointRefer-style global fusion over the whole cloud, no
# instance bounds in the encoder and no BCR, trained from scratch (no checkpoint of its kind to start from)
# with the from-scratch learning rates of config/compassnet.yaml. BENCHMARKS.md states each row's budget.
base: compassnet_default.yaml
model:
  fusion: global
  encoder:
    instance_bounded: false
    num_centres: [192, 48]
    radii: [0.07, 0.16]
  bcr:
    enabled: false
train:
  init_from: null
  lr_ici: 1.0e-3
  lr_bcr: 3.0e-4
