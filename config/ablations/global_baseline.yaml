# Ablation: global-fusion baseline: PointRefer-style cross-attention over the whole cloud, no instance bounds anywhere (scene-level encoder), no BCR
# Run: compass-train --config config/ablations/global_baseline.yaml --data DIR --out runs/global_baseline
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  fusion: global
  encoder:
    instance_bounded: false
    num_centres: [192, 48]
    radii: [0.07, 0.16]
  bcr:
    enabled: false
