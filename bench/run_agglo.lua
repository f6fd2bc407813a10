-- The agglo side of bench/compare_lammps.py: reads a particle file, runs `steps` steps of the
-- production loop (linked_cells + adhesive_friction + velocity_verlet, ice, no recorders) and
-- writes the timing as JSON. Threads: OMP_NUM_THREADS.
--
--   agglo run bench/run_agglo.lua file=two.txt steps=2000 [dt=1.368e-11] [warmup=50]
--                                 [repeat=1] [out=timing.json] [skin=0.1] [sort_every=0]
--                                 [segments=1] [fragments=false] [timing=false]
-- `repeat` runs the same steps that many times from the same start (fresh simulation each
-- time) and reports the minimum wall time (the machine is shared: noise only adds time).
-- `fragments=true` also reports the fragments and growth efficiency at the end (a whole
-- collision run this way is the paper-size timing run of docs/performance.md). `timing=true`
-- also prints the wall time of each engine (last repeat).
local here = debug.getinfo(1, "S").source:match("^@(.*)/[^/]*$") or "."
package.path = here .. "/../scenes/lib/?.lua;" .. package.path
local ice = require("ice")
local J = ice.derived()

local file = assert(arg.file, "file=PARTICLES required")
local steps = arg.steps or 2000
local dt = arg.dt or 0.05 * J.t_c
local warmup = arg.warmup or 0
local reps = arg["repeat"] or 1
local segments = arg.segments or 1    -- >1: report each of that many pieces of the run
local seg = {}
local grains = agglo.io.read_particles{ file = file, density = ice.density }

local best, times, info, info_fragments = math.huge, {}, nil, nil
for rep = 1, reps do
  local sim = agglo.simulation{ dt = dt, timing = arg.timing or false }
  sim:add_particles(grains)
  sim:add(agglo.collider.linked_cells{ skin = arg.skin or 0.1, sort_every = arg.sort_every or 0 })
  sim:add(agglo.law.adhesive_friction{ material = ice, xi_crit = arg.xi_crit or 0.8e-9 })
  sim:add(agglo.integrator.velocity_verlet{})
  sim:energy()  -- set-up (initial bonds) before timing
  local c0 = sim:contacts()
  if warmup > 0 then sim:run{ steps = warmup } end
  local t0 = agglo.clock()
  if segments > 1 then
    -- The same run in pieces, with the cost and the contact count of each (does the rate hold
    -- while contacts multiply?).
    local per = math.ceil(steps / segments)
    local done = 0
    while done < steps do
      local k = math.min(per, steps - done)
      local ts = agglo.clock()
      sim:run{ steps = k }
      done = done + k
      local w = agglo.clock() - ts
      seg[#seg + 1] = { step = sim.step, time = sim.time, contacts = sim:contacts(),
                        seconds_per_particle_step = w / (grains.n * k) }
      print(string.format("  step %8d  t = %.4g us  contacts %7d  %.4g us per particle-step",
                          sim.step, sim.time * 1e6, sim:contacts(), 1e6 * w / (grains.n * k)))
    end
  else
    sim:run{ steps = steps }
  end
  local wall = agglo.clock() - t0
  times[#times + 1] = wall
  if wall < best then best = wall end
  local e = sim:energy()
  if arg.timing and rep == reps then
    for _, t in ipairs(sim:timings()) do
      print(string.format("  %-28s %8.3f s  %7.4f us per particle-step", t.name, t.seconds,
                          1e6 * t.seconds / (grains.n * (steps + warmup))))
    end
  end
  if arg.fragments then
    local f = agglo.analysis.fragments(sim, {})
    print(string.format("  fragments %d, largest %d, second %d, third %d, f_gro %.3f",
                        f.n_fragments, f.n_largest, f.n_second, f.n_third, f.f_gro))
    info_fragments = f
  end
  info = { contacts_initial = c0, contacts_final = sim:contacts(),
           kinetic_final = e["kinetic.translational"] + e["kinetic.rotational"],
           ledger_total = e.total }
end

local n = grains.n
local r = { code = "agglo", n_particles = n, steps = steps, dt = dt, warmup = warmup,
            threads = tonumber(os.getenv("OMP_NUM_THREADS") or "0") or 0,
            skin = arg.skin or 0.1, sort_every = arg.sort_every or 0,
            loop_seconds = best, loop_seconds_all = times,
            seconds_per_particle_step = best / (n * steps),
            contacts_initial = info.contacts_initial, contacts_final = info.contacts_final,
            kinetic_final = info.kinetic_final, ledger_total = info.ledger_total,
            segments = #seg > 0 and seg or nil, fragments = info_fragments }
if arg.out then agglo.write_json(arg.out, r) end
print(string.format("agglo: %d grains, %d steps, threads %s: %.3f s (min of %d), %.4g us per particle-step, contacts %d -> %d",
                    n, steps, os.getenv("OMP_NUM_THREADS") or "default", best, reps,
                    1e6 * r.seconds_per_particle_step, info.contacts_initial, info.contacts_final))
