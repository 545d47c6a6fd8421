# The Visuomotor Agent judges its own progress in its reply; no separate call.
name: self
