# @package _global_
# The paper's training choices, which are the typed schema's defaults: FACTR's blur curriculum
# (start scale 7, held 2/3 of training, then a linear decay), image and tau_ext as the encoder's
# only tokens, the EMA factor gamma = 0.1, demonstrations only (no DAgger round). This file sets
# nothing beyond its name; `preset=small recipe=paper` is the paper's setting at small size.
recipe_name: paper
