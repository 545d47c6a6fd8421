# A separate Verify Agent call after every interaction (the paper).
name: llm
