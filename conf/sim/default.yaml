# The procedural pybullet world (vlv.sim).
defaults:
  - /schema/sim/sim@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
world_seed: 0             # all houses derive from this; another value gives wholly new houses
renderer: tiny            # tiny (TinyRenderer, CPU) | egl (pybullet EGL plugin, probed first)
image_size: ${scale.image_size}
grid_resolution: 0.05     # metres per occupancy cell
rooms: [5, 12]            # rooms per house (min, max)
one_finish: 0.0           # probability a house has one floor and one wall finish in every room
                          # (walls and floors then alias across rooms; layouts and furniture stay)
style: v1                 # v1: the houses of every committed result | v2: the same houses plus the
                          # room-typical fixtures, lamps and clutter of vlv.sim.decor
splits: {train: 15, test: 5, video: 85}   # the paper's house counts, fixed (every house seed derives from
                                          # them; vlv.sim.sim_config refuses others); scale.houses uses fewer
