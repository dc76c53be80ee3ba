# Ablation: without BCR (no TG-Softmax, no TP-HardNeg)
# Run: compass-train --config config/ablations/no_bcr.yaml --data DIR --out runs/no_bcr
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
model:
  bcr:
    enabled: false
