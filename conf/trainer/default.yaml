# Optimisation (paper / FACTR): AdamW lr 3e-4, weight decay 0.05, cosine schedule with 250
# warm-up steps (clipped to max_steps // 10 for short runs), batch 128, 20k steps at paper size.
# Every key and default: pact.config.stages.TrainerConfig (numbers from pact.common.paper); presets override.
