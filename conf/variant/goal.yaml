# @package _global_
# NavHarness with goal-boundary compression (the paper).
defaults:
  - override /harness: navharness
  - override /memory: goal
