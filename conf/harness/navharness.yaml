# NavHarness: Goal, Visuomotor, Verify and Memory agents (Algorithm 1).
name: navharness
max_reply_retries: 2     # extra attempts after a malformed reply
max_batch: 20            # primitives per Visuomotor reply; longer batches are cut
temperature: null        # null: the backbone's setting
jpeg_quality: 85
max_keyframes: 8
goal_mode: adaptive       # adaptive (the paper) | fixed: one up-front plan, never revised
images:                  # which frames are attached to each call
  current: true
  keyframes: true
  recent_frames: 2
  max_images: 8
