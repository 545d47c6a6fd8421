# Walks straight ahead from the start pose, then stops.
name: forward
steps: 40                # FORWARDs before STOP (10 m)
stop_on_collision: true  # stop at the first blocked step
