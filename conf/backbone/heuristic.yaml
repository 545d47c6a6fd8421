# The offline default: a deterministic rule-based stand-in for a VLM (OpenCV on the images,
# the embedded benchmark's instruction grammar). No network, no model weights.
name: heuristic
model: heuristic
hfov: 90.0              # camera horizontal field of view (degrees); match env.hfov
camera_height: 1.25     # metres; the embedded benchmark's camera height
tokens_per_image: 425   # usage estimate per attached image
chars_per_token: 4.0    # usage estimate for text
