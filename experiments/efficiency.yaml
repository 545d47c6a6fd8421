# @package _global_
# Table 2: Native (single agent + truncation), Off (NavHarness, no compression), Goal (the paper).
# The report's Total ratio is 100 * mean T(Goal) / mean T(Off) for matching rows.
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      variant: native,off,goal
