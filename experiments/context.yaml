# @package _global_
# Fig. 3: input tokens per decision over long episodes, compression off vs goal-boundary.
defaults:
  - override /env: embedded_rxr
run:
  max_interactions: 120
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      variant: off,goal
