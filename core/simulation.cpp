#include "core/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/progress.hpp"

namespace agglo {

const char* to_string(EngineKind k) {
  switch (k) {
    case EngineKind::Collider: return "collider";
    case EngineKind::Law: return "law";
    case EngineKind::Integrator: return "integrator";
    case EngineKind::Recorder: return "recorder";
    case EngineKind::Generic: return "generic";
  }
  return "?";
}

void Simulation::add(std::unique_ptr<Engine> e) {
  if (!e) throw Error("null engine added", "Simulation");
  engines_.push_back(std::move(e));
  if (set_up_) engines_.back()->setup(*this);
}

Engine* Simulation::find(const std::string& name) const {
  for (const auto& e : engines_)
    if (e->name() == name) return e.get();
  return nullptr;
}

double Simulation::reach() const {
  double r = 0;
  for (const auto& e : engines_) r = std::max(r, e->reach());
  return r;
}

double Simulation::stable_dt_limit() const {
  double lim = std::numeric_limits<double>::infinity();
  for (const auto& e : engines_) {
    const double d = e->max_stable_dt(*this);
    if (d > 0) lim = std::min(lim, d);
  }
  return lim;
}

void Simulation::check_dt() {
  if (!(scene.dt > 0))
    throw Error("time step dt = " + format_number(scene.dt) + " s must be positive", "Simulation",
                "set dt in the scene");
  checked_dt_ = scene.dt;
  if (allow_unstable_dt) return;
  const double lim = stable_dt_limit();
  if (scene.dt > lim)
    throw Error("time step dt = " + format_number(scene.dt) + " s exceeds the stability limit " +
                    format_number(lim) + " s",
                "Simulation", "use dt <= " + format_number(lim) + " s, or allow_unstable_dt = true");
}

void Simulation::setup() {
  if (set_up_) return;
  set_up_ = true;
  for (auto& e : engines_) e->setup(*this);
  // The first half kick needs the forces of the initial configuration (and there is no
  // previous evaluation: its forces are zero).
  auto& p = scene.particles;
  if (keep_prev_force_) p.prev_force.assign(p.size(), Vec3::Zero());
  std::fill(p.force.begin(), p.force.end(), Vec3::Zero());
  std::fill(p.torque.begin(), p.torque.end(), Vec3::Zero());
  for (auto& e : engines_)
    if (e->kind() == EngineKind::Collider || e->kind() == EngineKind::Law) e->step(*this);
  for (auto& e : engines_) e->start(*this);
}

// Below this many particles the pass runs on one thread: handing out the work would cost
// more than it saves.
constexpr long kPassParallelMin = 1024;

void Simulation::particle_pass() {
  auto& p = scene.particles;
  // With the previous forces kept, the pass clears the spare array, which then becomes the
  // force array: the forces just used stay, as prev_force, without a copy.
  if (keep_prev_force_ && p.prev_force.size() != p.size()) p.prev_force.resize(p.size());
  Vec3* const cleared = (keep_prev_force_ ? p.prev_force : p.force).data();
  Vec3* const torque = p.torque.data();
  // The same cuts as the engines' other particle loops, so that each thread clears the
  // forces it will accumulate (no cache lines moved between cores).
  pass_pieces_ = parallel_pieces(long(p.size()), kPassParallelMin, [&](int piece, long b, long e) {
    for (auto& en : engines_) en->move_piece(*this, piece, b, e);
    for (auto& en : engines_) en->observe_piece(*this, piece, b, e);
    std::fill(cleared + b, cleared + e, Vec3::Zero());
    std::fill(torque + b, torque + e, Vec3::Zero());
  }, &scene.particle_cuts);
  if (keep_prev_force_) p.prev_force.swap(p.force);
}

void Simulation::begin_step() {
  setup();
  for (auto& e : engines_) e->begin_step(*this);
  particle_pass();
}

void Simulation::step() {
  setup();
  if (scene.dt != checked_dt_) check_dt();  // also for single steps, once per new dt
  if (!timing) {
    begin_step();
    for (auto& e : engines_) e->step(*this);
    pass_pieces_ = 0;
    return;
  }
  using clock = std::chrono::steady_clock;
  const size_t n = engines_.size();
  engine_seconds_.resize(n + 1, 0.0);
  auto lap = [t = clock::now()](double& acc) mutable {
    const auto now = clock::now();
    acc += std::chrono::duration<double>(now - t).count();
    t = now;
  };
  double ignore = 0;
  lap(ignore);
  for (size_t k = 0; k < n; ++k) engines_[k]->begin_step(*this), lap(engine_seconds_[k]);
  particle_pass();
  lap(engine_seconds_[n]);
  for (size_t k = 0; k < n; ++k) engines_[k]->step(*this), lap(engine_seconds_[k]);
  pass_pieces_ = 0;
}

std::vector<Simulation::EngineTime> Simulation::timings() const {
  std::vector<EngineTime> t;
  for (size_t k = 0; k < engines_.size(); ++k)
    t.push_back({engines_[k]->name(), k < engine_seconds_.size() ? engine_seconds_[k] : 0.0});
  t.push_back({"particle_pass", engine_seconds_.size() > engines_.size() ? engine_seconds_.back() : 0.0});
  return t;
}

uint64_t Simulation::run(const RunOptions& o) {
  setup();
  check_dt();
  if (o.steps == 0 && o.time <= 0 && !o.until)
    throw Error("run needs steps, time or until", "Simulation.run");
  stop_requested_ = false;
  const double start_time = scene.time;
  // Number of steps for a duration, rounded so that round-off in time does not add a step.
  const uint64_t time_steps =
      o.time > 0 ? uint64_t(std::llround(std::ceil(o.time / scene.dt - 1e-9))) : 0;
  uint64_t goal = o.steps;
  if (time_steps) goal = goal ? std::min(goal, time_steps) : time_steps;

  ProgressBar bar(o.progress, goal, start_time, scene.dt);
  run_ = {true, scene.step, goal ? scene.step + goal : 0};
  struct Inactive {
    RunProgress& r;
    ~Inactive() { r.active = false; }
  } inactive{run_};
  uint64_t done = 0;
  try {
    while (!stop_requested_ && (goal == 0 || done < goal)) {
      // `until` looks at every step; the last step of the run is settled below anyway.
      step_unobserved_ = !o.until && (goal == 0 || done + 1 < goal) && !observed(scene.step + 1);
      step();
      ++done;
      bar.update(done, scene.time);
      if (o.until && o.until(*this)) break;
    }
  } catch (...) {
    settle();  // the state written by the error's checkpoint is that of one instant
    throw;
  }
  settle();
  if (o.before_finish) o.before_finish(*this);
  bar.finish(done, scene.time);
  for (auto& e : engines_) e->finish(*this);
  return done;
}

bool Simulation::observed(uint64_t step) const {
  for (const auto& e : engines_)
    if (e->observes(step)) return true;
  return false;
}

void Simulation::settle() {
  step_unobserved_ = false;
  for (auto& e : engines_) e->settle(*this);
}

void Simulation::measure_energy() {
  setup();
  scene.energy.clear_states();
  for (const auto& e : engines_) e->measure_energy(*this, scene.energy);
}

}  // namespace agglo
