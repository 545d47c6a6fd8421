# @package _global_
# Table 1: the single tool-calling agent vs NavHarness with compression off, per env.
# Add backbones on the command line: navharness +experiment=navigation backbone=openai,anthropic
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      variant: single,off
      env: embedded_r2r,embedded_rxr
