# Ablation: without gated propagation: nearest region only, additive injection
# Run: compass-train --config config/ablations/no_gated_propagation.yaml --data DIR --out runs/no_gated_propagation
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  ici:
    propagation: nearest
    gate: add
