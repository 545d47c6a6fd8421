# Qwen-VL on Alibaba Cloud DashScope through litellm. Needs DASHSCOPE_API_KEY.
# litellm's default endpoint is the mainland one (dashscope.aliyuncs.com); elsewhere set
#   backbone.api_base=https://dashscope-intl.aliyuncs.com/compatible-mode/v1
# Through OpenRouter instead (cost then reads 0: litellm's cost map has no OpenRouter Qwen entry):
#   backbone=qwen backbone.model=openrouter/qwen/qwen2.5-vl-72b-instruct backbone.api_key_env=OPENROUTER_API_KEY
name: litellm
preset: qwen
model: dashscope/qwen3-vl-plus
api_base: null
api_key_env: DASHSCOPE_API_KEY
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
