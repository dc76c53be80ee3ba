# Ablation of the default recipe on the real split: ICI kept, BCR removed. Trained like the global-fusion
# baseline (config/compassnet_default_baseline.yaml: the default's data, views, written intents and heads,
# from scratch, 1200 steps), with the default's instance-bounded encoder and ICI fusion, so that this row
# against the baseline is what ICI adds, and config/default_ablations/full.yaml against this row is what BCR adds.
# Run: compass-train --config config/default_ablations/no_bcr.yaml --data data/mixed_jit --out runs/default_no_bcr
base: ../compassnet_default_baseline.yaml
model:
  fusion: ici
  encoder:
    instance_bounded: true
    num_centres: [64, 16]
    radii: [0.2, 0.45]
  bcr:
    enabled: false
