# The recipe of the shipped default checkpoint (checkpoints/compassnet): CompassNet (ICI + BCR) fine-tuned
# from the partial-view procedural checkpoint (checkpoints/compassnet_small_partial) on a benchmark whose
# compositions mix procedural and real training meshes, every training instance deformed (--shape-jitter),
# seen by one noisy depth camera as the perception stage hands such a view over (train.view: perceived: the
# table band and the flying pixels the stack removes are removed), with written training intents swapped in
# for half of the generated query texts. The intent classifier is fitted to the written bank and the generated texts in equal shares before
# the first step and then kept frozen (main training on templated texts drifts it away from people's words).
# docs/compassnet.md has the commands.
base: compassnet.yaml
train:
  view: perceived
  batch_size: 8
  queries_per_composition: 6
  max_steps: 1200
  lr_ici: 5.0e-4
  lr_bcr: 1.5e-4
  warmup_steps: 50
  checkpoint_every_steps: 200
  init_from: checkpoints/compassnet_small_partial
  intents: benchmark/training_intents.json
  intent_rate: 0.5
  intent_bank_weight: 0.5
  freeze_intent_classifier: true
