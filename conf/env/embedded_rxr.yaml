# Embedded RxR-CE-like benchmark in procedurally generated MiniWorld houses (runs anywhere).
# Episodes are generated on first use and cached in $NAVHARNESS_DATA/embedded or
# ~/.cache/navharness/embedded (or read from data_dir). See navharness/plugins/envs/embedded/.
name: embedded
kind: rxr                 # 15-25 m paths through 3-7 rooms, 60-120 word instructions
split: val_unseen         # train | val_seen (seen houses) | val_unseen | test (unseen houses)
num_houses: 10
episodes_per_house: 10
seed: 0
width: 640
height: 480
hfov: 90
depth: false
turn_degrees: 15         # the paper uses 15 for both; official RxR-CE uses 30
forward_meters: 0.25
move_budget: 500          # movement primitives; STOP costs none
success_distance: 3.0
data_dir: null
