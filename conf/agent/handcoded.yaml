# The team's own rule in the ad hoc slot: the all-hand-coded team baseline.
defaults:
  - handcoded_settings
  - _self_
name: handcoded
