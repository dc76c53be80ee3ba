# The next candidate for the default: the default recipe, with the intent classifier fitted to the written
# bank and the generated texts in equal shares before the first step and then kept frozen (main training on
# templated texts drifts it away from people's words). Not yet trained; it replaces the default only if it
# does better on the validation split with the calibration intents (docs/compassnet.md, "Chosen on
# validation").
base: compassnet_default.yaml
train:
  intent_bank_weight: 0.5
  freeze_intent_classifier: true
