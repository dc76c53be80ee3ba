# The paper's CompassNet (ICI + BCR) without the project's intent matching: the "full" row of the
# ablation table, which every paper ablation below switches one module off from.
# Run: compass-train --config config/ablations/paper.yaml --data DIR --out runs/paper
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
model:
  head:
    intent_match: false
