# The baseline: one tool-calling agent with native context management (memory=none|truncate).
name: single_agent
tool_mode: auto          # auto | tools | json (auto: the backbone's tool calling where it has it)
max_reply_retries: 2
max_batch: 20
temperature: null
jpeg_quality: 85
