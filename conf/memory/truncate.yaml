# "Native": keep the last K interactions and/or fit an estimated token budget.
name: truncate
keep_last: 8
token_budget: null
chars_per_token: 4.0
tokens_per_image: 765
compact: false          # harness=single_agent: summarise dropped turns with the same model
