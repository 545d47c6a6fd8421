# Random primitives, seeded per episode (run.seed and the episode id).
name: random
stop_prob: 0.05      # chance that a primitive is STOP
forward_prob: 0.5    # chance of FORWARD otherwise; LEFT and RIGHT share the rest
batch: 4             # primitives per decision
