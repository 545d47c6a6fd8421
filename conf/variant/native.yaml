# @package _global_
# The paper's Native row: one tool-calling agent, native truncation.
defaults:
  - override /harness: single_agent
  - override /memory: truncate
