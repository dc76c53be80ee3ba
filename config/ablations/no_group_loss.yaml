# Ablation: without the group relevance loss L_grp
# Run: compass-train --config config/ablations/no_group_loss.yaml --data DIR --out runs/no_group_loss
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
# the paper's ablations are measured on the paper's model: without the project's intent matching
model:
  head:
    intent_match: false
  ici:
    group_loss: false
