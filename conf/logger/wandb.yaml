# One W&B run per Hydra job (offline unless WANDB_API_KEY is set or mode is given).
name: wandb
project: navharness
entity: null
mode: null
tags: null
init_timeout_s: 30.0
