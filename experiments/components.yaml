# @package _global_
# What the paper could not isolate: goal generation vs verification.
# Adaptive goals (the Goal Agent after every update) vs a fixed up-front plan, crossed with
# a separate Verify Agent, self-verification and no verification.
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      verifier: llm,self,none
      harness.goal_mode: adaptive,fixed
