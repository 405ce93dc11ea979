# The paper's protocol: trials in a right, forward, left, backward cycle, 15 per direction,
# a fresh partner draw per trial, the same seeds across conditions (each condition meets the
# same partners). Every key and default: pact.config.stages.EvalConfig.
name: default
