-- The experiment of Arakawa, Tanaka & Kokubo (2023): two BPCA ice aggregates collide at
-- relative speed v and normalised impact parameter B (B^2 = b2). Writes summary.json,
-- energy.csv, VTK snapshots (+ .pvd) and a PNG of the snapshots into `out`, and prints the
-- fragments, the growth efficiency and the energy breakdown.
--
--   agglo run scenes/aggregate_collision.lua [n=2000] [v=39.8] [b2=0.5] [xi_crit=0.8e-9] ...
--
-- Defaults: the paper's material, v, B^2 and xi_crit, with smaller aggregates (the paper has
-- n = 50000 each) and a run time scaled with the aggregate size (t_end = 8 us x (R_tar +
-- R_pro) / 14.6 um, the paper's 8 us for its 7.3 um aggregates), so it runs in minutes here.
local ice = require("ice")
local J = ice.derived()

local n = arg.n or 2000                        -- grains in the target
local n_pro = arg.n_projectile or n            -- grains in the projectile
local v = arg.v or 39.8                        -- m/s, relative speed
local b2 = arg.b2 or 0.5                       -- B^2
local xi_crit = arg.xi_crit or 0.8e-9          -- m
local seed = arg.seed or 1
local dt = (arg.dt_tc or 0.05) * J.t_c         -- s (t_c = sqrt(m delta_c / F_c))
local out = arg.out or "out/aggregate_collision"
local snapshots = arg.snapshots or 8           -- VTK snapshots over the run (0: none)
local picture = arg.picture ~= false           -- PNG of the snapshots
local law_options = {                          -- sub-model switches (docs/physics.md)
  material = ice, xi_crit = xi_crit, t_vis = arg.t_vis or ice.t_vis,
  friction = arg.friction ~= false, rolling = arg.rolling ~= false,
  sliding = arg.sliding ~= false, twisting = arg.twisting ~= false,
  viscous = arg.viscous ~= false,
  jkr_tolerance = arg.jkr_tolerance or 1e-12,  -- relative tolerance of the a(delta) Newton solve
}
agglo.mkdir(out)

-- Aggregates built at the JKR equilibrium distance, so that no relaxation energy is booked
-- as collisional dissipation (hit-and-stick would leave every contact at delta = 0).
local t_build = agglo.clock()
local target = agglo.build.bpca{ material = ice, n = n, seed = 2 * seed - 1, overlap = J.delta0 }
local projectile = agglo.build.bpca{ material = ice, n = n_pro, seed = 2 * seed, overlap = J.delta0 }
local tar_props = agglo.analysis.aggregate{ particles = target }
local pro_props = agglo.analysis.aggregate{ particles = projectile }
local pair = agglo.build.collision{ target = target, projectile = projectile, v = v, b2 = b2,
                                    seed = seed, gap = arg.gap or 0.02 * ice.radius }
local r_sum = tar_props.characteristic_radius + pro_props.characteristic_radius
local t_end = arg.t_end or 8e-6 * r_sum / 14.6e-6
print(string.format("aggregates: %d + %d grains, R_c = %.3f + %.3f um, built in %.1f s",
                    n, n_pro, tar_props.characteristic_radius * 1e6,
                    pro_props.characteristic_radius * 1e6, agglo.clock() - t_build))

local sim = agglo.simulation{ dt = dt }
sim:add_particles(pair)
-- skin 0.5 r: fewer list rebuilds while grains move at tens of m/s (~12 % faster than 0.1).
-- sort_every = 4 renumbers the grains into cell order every 4 list builds, so that each
-- thread's grains stay together in space: 1.6 times faster here on 2 threads (the aggregates
-- are built in no spatial order), a quarter less time at 10^5 grains (docs/performance.md).
-- Grain indices then change during the run (no recorder here uses them; a resumed run
-- renumbers as the original did). sort_every=0 keeps them.
sim:add(agglo.collider.linked_cells{ skin = arg.skin or 0.5, sort_every = arg.sort_every or 4 })
sim:add(agglo.law.adhesive_friction(law_options))
sim:add(agglo.integrator.velocity_verlet{})
sim:add(agglo.monitor.energy_guard{})          -- an exploding energy stops the run
local steps = math.ceil(t_end / dt)
sim:add(agglo.recorder.energy_csv{ every = math.max(1, steps // 400), file = out .. "/energy.csv" })
if snapshots > 0 then
  sim:add(agglo.recorder.vtk{ every = math.max(1, steps // snapshots), dir = out .. "/snapshots" })
end

-- The ledger is referenced to the start: energies booked while setting up the initial
-- contacts are part of the initial state, not of the collision.
local e0 = sim:energy()
local contacts0 = sim:contacts()
print(string.format("run: v = %g m/s, B^2 = %g, xi_crit = %g nm, dt = %.3g s (%.3g t_c), " ..
                    "t_end = %.3g us (%d steps), %d contacts",
                    v, b2, xi_crit * 1e9, dt, dt / J.t_c, t_end * 1e6, steps, contacts0))
print(string.format("time step: t_c = sqrt(m1 delta_c / F_c) = %.4g s; dt = %.3g t_c; stability " ..
                    "limit %.3g s = %.3g t_c (docs/accuracy.md: 0.05 t_c recommended)",
                    J.t_c, dt / J.t_c, sim:stable_dt(), sim:stable_dt() / J.t_c))

-- Optional early end: fragments separated and no longer exchanging energy, decided over
-- windows of `window` steps: no contact made or broken and the dissipated energy grew by
-- less than 1e-6 of the initial kinetic energy.
local stop_when = nil
if arg.stop_when_separated then
  local window, last_contacts, last_dissipated = arg.window or 20000, -1, -1
  stop_when = function(s)
    if s.step % window ~= 0 then return false end
    local e, c = s:energy(), s:contacts()
    local quiet = c == last_contacts and
                  math.abs(e.dissipated - last_dissipated) < 1e-6 * e0["kinetic.translational"]
    last_contacts, last_dissipated = c, e.dissipated
    return quiet
  end
end

local t_run = agglo.clock()
sim:run{ time = t_end, progress = arg.progress ~= false, stop_when = stop_when }
local wall = agglo.clock() - t_run

local frag = agglo.analysis.fragments(sim, { n_target = n, n_projectile = n_pro })
local e1 = sim:energy()
local function booked(name) return (e1["dissipated." .. name] or 0) - (e0["dissipated." .. name] or 0) end
local dissipated = { rolling = booked("rolling"), sliding = booked("sliding"),
                     twisting = booked("twisting"), connection = booked("connection"),
                     viscous = booked("viscous") }
dissipated.total = dissipated.rolling + dissipated.sliding + dissipated.twisting +
                   dissipated.connection + dissipated.viscous
local k0 = e0["kinetic.translational"] + e0["kinetic.rotational"]
local k1 = e1["kinetic.translational"] + e1["kinetic.rotational"]

local summary = {
  n_target = n, n_projectile = n_pro, n_largest = frag.n_largest, n_second = frag.n_second,
  n_third = frag.n_third, n_fragments = frag.n_fragments, f_gro = frag.f_gro,
  fragment_sizes = frag.sizes, v = v, b2 = b2, xi_crit = xi_crit, seed = seed,
  dt = dt, dt_tc = dt / J.t_c, t_c = J.t_c, stable_dt = sim:stable_dt(), steps = sim.step, time = sim.time, wall_seconds = wall,
  particle_steps_per_second = (n + n_pro) * sim.step / wall,
  contacts_initial = contacts0, contacts_final = sim:contacts(),
  target = tar_props, projectile = pro_props,
  energy = { initial_kinetic = k0, final_kinetic = k1, dissipated = dissipated,
             stored_change = e1.stored - e0.stored,
             ledger_error = (e1.total - e0.total) / k0, unit_Fc_delta_c = J.energy_unit },
}
agglo.write_json(out .. "/summary.json", summary)

local function line(name, joules)
  print(string.format("  %-11s %11.4e J  %9.2f F_c delta_c  %6.2f %% of E_kin", name, joules,
                      joules / J.energy_unit, 100 * joules / k0))
end
print(string.format("\nfragments: N_lar = %d, N_2nd = %d, N_3rd = %d (%d fragments)",
                    frag.n_largest, frag.n_second, frag.n_third, frag.n_fragments))
print(string.format("growth efficiency f_gro = %.4f", frag.f_gro))
print("energy:")
line("initial kin", k0)
line("final kin", k1)
for _, name in ipairs{ "rolling", "sliding", "twisting", "connection", "viscous", "total" } do
  line(name, dissipated[name])
end
print(string.format("ledger error %.2e of E_kin; %d steps in %.1f s (%.3g us per particle-step)",
                    summary.energy.ledger_error, sim.step, wall,
                    1e6 * wall / ((n + n_pro) * sim.step)))
print("wrote " .. out .. "/summary.json, energy.csv" .. (snapshots > 0 and ", snapshots/" or ""))

if snapshots > 0 and picture then
  -- The plotting tool lies in tools/ next to scenes/: found from this script's path, so that
  -- the scene also runs from another directory.
  local root = debug.getinfo(1, "S").source:match("^@(.+)/scenes/[^/]*$") or "."
  local cmd = string.format("/usr/bin/python3 %q %q %q", root .. "/tools/plot_snapshots.py",
                            out .. "/snapshots", out .. "/snapshots.png")
  if os.execute(cmd) then print("wrote " .. out .. "/snapshots.png") end
end
