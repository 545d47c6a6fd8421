# A local Ollama server (no key). `ollama_chat/` uses Ollama's /api/chat, which keeps roles and
# per-message images; pull a vision model first, e.g. `ollama pull qwen2.5vl:7b`.
name: litellm
preset: ollama
model: ollama_chat/qwen2.5vl:7b
api_base: http://127.0.0.1:11434
api_key_env: null
require_api_key: false
temperature: 0.0
max_tokens: 1024
timeout_s: 300.0
max_retries: 4
backoff_base_s: 0.5
backoff_max_s: 8.0
concurrency: 2
cache_dir: null       # e.g. ${hydra:runtime.cwd}/.cache/responses to replay identical calls for free
supports_tools: true
extra: {}             # more litellm.acompletion kwargs: +backbone.extra.reasoning_effort=low
input_cost_per_mtok: null         # USD per million tokens; null: litellm's cost map (0 for a model it lacks)
output_cost_per_mtok: null
cached_input_cost_per_mtok: null  # cache reads; null: the map's, else the input price
