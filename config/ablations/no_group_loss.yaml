# Ablation: without the group relevance loss L_grp
# Run: compass-train --config config/ablations/no_group_loss.yaml --data DIR --out runs/no_group_loss
# (`base:` loads config/compassnet.yaml first; only the fields below differ)
base: ../compassnet.yaml
model:
  ici:
    group_loss: false
