# @package _global_
# One tool-calling agent that keeps its whole history (Table 1's baseline).
defaults:
  - override /harness: single_agent
  - override /memory: none
