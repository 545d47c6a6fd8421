# @package _global_
# NavHarness with compression Off.
defaults:
  - override /harness: navharness
  - override /memory: none
