model:
  fusion: ici
  encoder:
    kind: pointnet2
    dim: 128
    instance_bounded: true
    grouping: knn
    ref_points: 512
    num_centres:
    - 64
    - 16
    radii:
    - 0.2
    - 0.45
    group_sizes:
    - 32
    - 16
    sa_dims:
    - 64
    - 128
  text:
    kind: minilm
    path: null
    freeze: true
    max_length: 32
  ici:
    num_regions: 16
    group_size: 32
    group_ref_points: 512
    component_radius: 0.02
    num_heads: 4
    background_token: true
    group_loss: true
    propagation: idw
    idw_power: 1
    k_p: 3
    gate: gate
    alpha_init: 1.0
  bcr:
    enabled: true
    tg_softmax: true
    tp_hardneg: true
    dim: 64
    tau: 0.1
    gamma: 2.0
    tau_h: 0.1
    margin: 0.2
    num_pos: 64
    num_neg: 128
    pos_threshold: 0.5
    neg_threshold: 0.1
  loss:
    focal_alpha: 0.25
    focal_gamma: 2.0
    dice_weight: 1.0
    lambda_grp: 1.0
    lambda_tg: 0.1
    lambda_tp: 0.1
    lambda_inst: 0.5
    lambda_match: 1.0
    lambda_cat: 0.5
  head:
    hidden: 64
    instance_score: max
    topk_fraction: 0.05
    abstain_threshold: 0.28
    intent_match: true
    match_dim: 128
    match_dropout: 0.1
    match_categories: true
    match_instance_level: true
    shape_prior: 1.0
train:
  epochs: 15
  max_steps: 1200
  batch_size: 8
  queries_per_composition: 6
  points_per_object: 512
  eval_points_per_object: 2048
  view: perceived
  augment_scale: 0.0
  augment_jitter: 0.0
  lr_ici: 0.0005
  lr_bcr: 0.00015
  lr_text: 1.0e-06
  weight_decay: 0.001
  warmup_steps: 50
  clip_backbone: 1.0
  clip_auxiliary: 5.0
  seed: 0
  num_workers: 0
  log_every: 10
  val_every_epochs: 1
  val_max_samples: 200
  checkpoint_every_steps: 200
  intent_warm_start_steps: 300
  intent_bank_weight: 0.5
  freeze_intent_classifier: true
  intents: benchmark/training_intents.json
  intent_rate: 0.5
  init_from: runs/default3/final
