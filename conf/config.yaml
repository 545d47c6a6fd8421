# The primary config: one choice per plugin group, then the run keys.
# Override from the CLI: `navharness backbone=openai memory=none run.episodes=10`,
# sweep with -m: `navharness -m memory=none,truncate,goal verifier=llm,self`.
defaults:
  - env: embedded_r2r
  - backbone: heuristic
  - memory: goal
  - verifier: llm
  - harness: navharness
  - logger: none
  - variant: null         # a named harness+memory pair: native, single, off, goal (conf/variant/)
  - _self_

run:
  episodes: null          # the first N episodes of the split; null = all
  episode_ids: null       # an explicit list of episode ids, e.g. [12, 40, 41]
  concurrency: 4          # episodes in flight at once
  resume: false           # continue the newest run with the same overrides (or hydra.run.dir)
  seed: 0
  max_interactions: 60    # T: external decisions per episode (the env has its own movement budget)
  save_frames: true       # JPEG frames beside each trace, for the viewer
  progress: true

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}   # job N; its overrides are in N/.hydra/overrides.yaml (and label report rows)
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [run.resume, run.progress, logger, env.data_dir, backbone.api_base, backbone.cache_dir]
