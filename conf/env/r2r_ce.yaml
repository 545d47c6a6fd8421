# R2R-CE (VLN-CE v1-3) in habitat on Matterport3D. Needs habitat-sim: see docs/vlnce.md.
name: habitat_vlnce
benchmark: r2r_ce
split: val_unseen
data_path: data/datasets/R2R_VLNCE_v1-3_preprocessed/{split}/{split}.json.gz
gt_path: data/datasets/R2R_VLNCE_v1-3_preprocessed/{split}/{split}_gt.json.gz  # nDTW reference
scenes_dir: data/scene_datasets
language: en
episode_ids_file: null  # e.g. a list of the Open-Nav 100 val_unseen episode ids (docs/vlnce.md)
forward_meters: 0.25
turn_degrees: 15
move_budget: 500
success_distance: 3.0  # VLN-CE's value; habitat-lab's own default is 0.2
width: 640
height: 480
hfov: 90  # VLN-CE's R2R-CE sensor
depth: false
sensor_height: 1.25
agent_height: 1.5
agent_radius: 0.1
allow_sliding: true  # as in VLN-CE's vlnce_task.yaml
