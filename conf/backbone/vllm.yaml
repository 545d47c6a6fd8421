# Any OpenAI-compatible server (vLLM, SGLang, LM Studio, navharness-serve, ...).
# Set the served model and the endpoint:
#   backbone=vllm backbone.model=hosted_vllm/Qwen/Qwen2.5-VL-7B-Instruct backbone.api_base=http://127.0.0.1:8000/v1
# The key is optional: sent when HOSTED_VLLM_API_KEY is set (e.g. for `vllm serve --api-key`).
# Deliberately not OPENAI_API_KEY, so a real OpenAI key is never sent to some other server.
# The default api_base is navharness-serve's default address, so
#   navharness-serve & navharness backbone=vllm backbone.model=hosted_vllm/heuristic
# runs the offline heuristic over real HTTP with provider-like usage accounting.
name: litellm
preset: vllm
model: hosted_vllm/Qwen/Qwen2.5-VL-7B-Instruct
api_base: http://127.0.0.1:8000/v1
api_key_env: HOSTED_VLLM_API_KEY
require_api_key: false
temperature: 0.0
max_tokens: 1024
timeout_s: 120.0
max_retries: 4
backoff_base_s: 0.5
backoff_max_s: 8.0
concurrency: 16
cache_dir: null       # e.g. ${hydra:runtime.cwd}/.cache/responses to replay identical calls for free
supports_tools: true
extra: {}             # more litellm.acompletion kwargs: +backbone.extra.reasoning_effort=low
input_cost_per_mtok: null         # USD per million tokens; null: litellm's cost map (0 for a model it lacks)
output_cost_per_mtok: null
cached_input_cost_per_mtok: null  # cache reads; null: the map's, else the input price
