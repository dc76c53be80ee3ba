# Ablation: without ICI: PointRefer-style global fusion (points attend to text), BCR kept
# Run: compass-train --config config/ablations/no_ici.yaml --data DIR --out runs/no_ici
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  fusion: global
