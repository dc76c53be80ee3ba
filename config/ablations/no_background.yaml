# Ablation: without the background token
# Run: compass-train --config config/ablations/no_background.yaml --data DIR --out runs/no_background
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  ici:
    background_token: false
