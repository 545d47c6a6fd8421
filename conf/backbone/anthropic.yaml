# Anthropic (Claude) through litellm. Needs ANTHROPIC_API_KEY in the environment.
# Usage: litellm folds cache reads/writes into prompt_tokens, so input includes them (see the plugin).
name: litellm
preset: anthropic
model: anthropic/claude-sonnet-4-5
api_base: null
api_key_env: ANTHROPIC_API_KEY
require_api_key: true
temperature: 0.0
max_tokens: 1024
timeout_s: 60.0
max_retries: 4
backoff_base_s: 0.5
backoff_max_s: 8.0
concurrency: 8
cache_dir: null       # e.g. ${hydra:runtime.cwd}/.cache/responses to replay identical calls for free
supports_tools: true
extra: {}             # more litellm.acompletion kwargs: +backbone.extra.reasoning_effort=low
input_cost_per_mtok: null         # USD per million tokens; null: litellm's cost map (0 for a model it lacks)
output_cost_per_mtok: null
cached_input_cost_per_mtok: null  # cache reads; null: the map's, else the input price
