# RxR-CE in habitat on Matterport3D. Needs habitat-sim: see docs/vlnce.md.
# Agent and camera follow VLN-CE's rxr_vlnce_english_task.yaml, except the turn step.
name: habitat_vlnce
benchmark: rxr_ce
split: val_unseen
role: guide
data_path: data/datasets/RxR_VLNCE_v0/{split}/{split}_{role}.json.gz
gt_path: data/datasets/RxR_VLNCE_v0/{split}/{split}_{role}_gt.json.gz  # nDTW reference
scenes_dir: data/scene_datasets
language: en  # en-US and en-IN; or hi-IN, te-IN, or null for all
episode_ids_file: null
forward_meters: 0.25
turn_degrees: 15  # the official RxR-CE config turns 30 deg; the paper uses 15 for both benchmarks
move_budget: 500
success_distance: 3.0
width: 640
height: 480
hfov: 79
depth: false
sensor_height: 0.88
agent_height: 0.88
agent_radius: 0.18
allow_sliding: false
