# Ablation of the default recipe on the real split: ICI and BCR, trained from scratch with the baseline's
# budget (config/compassnet_default_baseline.yaml: 1200 steps on the default's fine-tune data), so that it
# compares with config/default_ablations/no_bcr.yaml and the baseline at one budget. The shipped default
# instead starts from the procedural stage (2200 steps in all).
# Run: compass-train --config config/default_ablations/full.yaml --data data/mixed_jit --out runs/default_full
base: no_bcr.yaml
model:
  bcr:
    enabled: true
