# The global-fusion baseline of the default's comparison table: the default recipe's data, written intents
# and heads (intent matching and the frozen intent classifier included), on the raw partial views the default
# used before its perceived-view recipe, but PointRefer-style global fusion over the whole cloud, no instance
# bounds in the encoder and no BCR, trained from scratch (no checkpoint of its kind to start from) with the
# from-scratch learning rates of config/compassnet.yaml, on the default's fine-tune data, for 1200 steps: less
# than half of the default's 2800 in all (procedural stage 1600, fine-tune 1200). BENCHMARKS.md states it.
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
  view: partial               # as it was trained (the default then trained on partial views too)
  init_from: null
  max_steps: 1200
  checkpoint_every_steps: 200
  lr_ici: 1.0e-3
  lr_bcr: 3.0e-4
