# @package _global_
# Fig. 4: backbones x {single agent, NavHarness off, NavHarness goal}.
# Give the backbones: navharness +experiment=ablation backbone=openai,anthropic,qwen
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      variant: single,off,goal
