-- The parameter sweep of Arakawa, Tanaka & Kokubo (rolling friction paper): BPCA ice aggregate
-- collisions over xi_crit x v_col x B_off^2, run by `agglo sweep` (docs/sweeps.md).
--
--   agglo sweep scenes/sweep_rolling_friction.lua [scale=0.001] [grid=reduced] [seeds=1] [n=...]
--
--   scale   aggregate size as a fraction of the paper's 50 000 grains each (n = 50000 scale,
--           at least 20); scale=1 is the paper's size. n=... sets the grains directly.
--   grid    "full"    the paper: 7 xi_crit x 8 v_col x 13 B^2 = 728 cases
--           "reduced" 4 xi_crit (0.2, 0.8, 3.2, 12.8 nm) x 4 v_col (19.95, 31.6, 50.1, 79.4 m/s)
--                     x 5 B^2 (0, 3/12, 6/12, 9/12, 1) = 80 cases
--           "tiny"    2 xi_crit (0.8, 3.2 nm) x 2 v_col (19.95, 50.1 m/s) x 2 B^2 (0, 6/12) = 8
--   seeds   realisations per grid point (seed = 1..seeds: aggregates and orientation)
--   out     output folder (default out/sweep_rolling_friction_<grid>_n<n>)
local scale = arg.scale or 0.001
local grid = arg.grid or "reduced"
local n = arg.n or math.max(20, math.floor(50000 * scale + 0.5))
local nseeds = arg.seeds or 1

local xi_full = sweep.geometric(0.2e-9, 2, 7)                -- 0.2 x 2^j nm, j = 0..6
local v_full = {}
for i = 13, 20 do v_full[#v_full + 1] = 10 ^ (i / 10) end  -- 10^(0.1 i) m/s, i = 13..20
local b2_full = sweep.fractions(12)                          -- 0, 1/12, ..., 12/12

local grids = {
  full = { xi_crit = xi_full, v = v_full, b2 = b2_full },
  reduced = { xi_crit = { xi_full[1], xi_full[3], xi_full[5], xi_full[7] },
              v = { v_full[1], v_full[3], v_full[5], v_full[7] },
              b2 = { 0, 3 / 12, 6 / 12, 9 / 12, 1 } },
  tiny = { xi_crit = { xi_full[3], xi_full[5] }, v = { v_full[1], v_full[5] }, b2 = { 0, 6 / 12 } },
}
local g = grids[grid] or error("grid must be full, reduced or tiny, not '" .. tostring(grid) .. "'")

local fixed = { n = n, snapshots = 0, picture = false, progress = false }
-- The scene renumbers the grains into cell order every 4 list builds by default; grain
-- indices then change mid-run, and the analysis goes by aggregate, not index. Large aggregates
-- still name the value, as they did before it was the default: a fixed value is part of each
-- case's id.
if n >= 5000 then fixed.sort_every = 4 end

return {
  name = "rolling_friction_" .. grid,
  scene = "scenes/aggregate_collision.lua",
  out = arg.out or string.format("out/sweep_rolling_friction_%s_n%d", grid, n),
  params = { xi_crit = g.xi_crit, v = g.v, b2 = g.b2, seed = sweep.range(1, nseeds) },
  -- No VTK/PNG per case, no progress bar in the logs.
  fixed = fixed,
  -- Slurm: one core per case at reduced size. At the paper's size 2 threads ran a whole case
  -- (2 x 50 000 grains, 8 us) in 0.56 h here (docs/performance.md); more threads than 2 were
  -- never measured. The time limit leaves room for slower cores and harder cases.
  slurm = { cpus_per_task = n >= 5000 and 2 or 1, time = n >= 5000 and "08:00:00" or "02:00:00" },
}
