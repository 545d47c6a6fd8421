# The paper: compress at verified goal completion (Memory Agent), keep raw history on revision.
name: goal
