# Ablation: without TG-Softmax
# Run: compass-train --config config/ablations/no_tg_softmax.yaml --data DIR --out runs/no_tg_softmax
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  bcr:
    tg_softmax: false
