"""env=embedded: a small R2R-CE / RxR-CE in procedurally generated MiniWorld houses.

Importing this package registers the plugin; MiniWorld (and with it pyglet/GL) is imported only
when the first observation is rendered. Layout: house.py (houses), geodesic.py (distances),
oracle.py (motion, shortest-path follower), instructions.py (+ INSTRUCTIONS.md, the grammar),
episodes.py (VLN-CE files, cache), world.py (MiniWorld), topdown.py (maps), environment.py.
"""

from navharness.plugins.envs.embedded.environment import EmbeddedEnvConfig, EmbeddedEnvironment, EmbeddedEpisodeEnv

__all__ = ["EmbeddedEnvConfig", "EmbeddedEnvironment", "EmbeddedEpisodeEnv"]
