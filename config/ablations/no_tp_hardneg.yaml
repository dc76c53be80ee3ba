# Ablation: without TP-HardNeg
# Run: compass-train --config config/ablations/no_tp_hardneg.yaml --data DIR --out runs/no_tp_hardneg
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  bcr:
    tp_hardneg: false
