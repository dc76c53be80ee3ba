# Ablation: without BCR (no TG-Softmax, no TP-HardNeg)
# Run: compass-train --config config/ablations/no_bcr.yaml --data DIR --out runs/no_bcr
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  bcr:
    enabled: false
