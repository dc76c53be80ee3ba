# The global-fusion baseline of the default's comparison table: the default recipe's data, views, written
# intents and heads (intent matching and the frozen intent classifier included), but PointRefer-style global
# fusion over the whole cloud, no instance bounds in the encoder and no BCR, trained from scratch (no
# checkpoint of its kind to start from) with the from-scratch learning rates of config/compassnet.yaml, on
# the default's fine-tune data, for 1200 steps: about half of the default's 2200 in all (procedural stage
# 1600, fine-tune 600); the same budget would be 2200. BENCHMARKS.md states it.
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
  max_steps: 1200
  checkpoint_every_steps: 200
  lr_ici: 1.0e-3
  lr_bcr: 3.0e-4
