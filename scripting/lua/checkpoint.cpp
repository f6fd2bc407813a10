// sim:save, sim:restore, signal handling around sim:run, and the `agglo resume` command.
#include "scripting/lua/checkpoint.hpp"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>

#include "core/checkpoint.hpp"
#include "core/error.hpp"
#include "scripting/lua/bindings.hpp"
#include "scripting/lua/commands.hpp"
#include "scripting/lua/lua_api.hpp"

namespace agglo::lua {
namespace {

constexpr const char* kContext = "agglo.checkpoint.context";

struct Track {
  int index = 0;  // 1-based, in order of agglo.simulation() calls
  int runs = 0, saves = 0;
};

struct Context {
  std::string script, cwd;
  std::map<std::string, std::string> overrides;
  int simulations = 0;
  std::map<const Simulation*, Track> tracks;
  std::unique_ptr<checkpoint::Checkpoint> resume;  // pending until `resumed`
  bool resumed = false;
  int resume_sim = 0, resume_ordinal = 0;
  std::string resume_point;  // "run" or "save"
};

int gc_context(lua_State* L) {
  static_cast<Context*>(lua_touserdata(L, 1))->~Context();
  return 0;
}

Context& context(lua_State* L) {
  if (lua_getfield(L, LUA_REGISTRYINDEX, kContext) == LUA_TUSERDATA) {
    auto* c = static_cast<Context*>(lua_touserdata(L, -1));
    lua_pop(L, 1);
    return *c;
  }
  lua_pop(L, 1);
  auto* c = new (lua_newuserdatauv(L, sizeof(Context), 0)) Context();
  lua_newtable(L);
  lua_pushcfunction(L, gc_context);
  lua_setfield(L, -2, "__gc");
  lua_setmetatable(L, -2);
  lua_setfield(L, LUA_REGISTRYINDEX, kContext);
  return *c;
}

Track& track(Context& ctx, const Simulation& sim) {
  auto it = ctx.tracks.find(&sim);
  if (it != ctx.tracks.end()) return it->second;
  Track& t = ctx.tracks[&sim];
  t.index = ++ctx.simulations;
  return t;
}

std::string encode(const std::map<std::string, std::string>& m) {
  std::string s;
  for (const auto& [k, v] : m) s += k + "=" + v + "\n";
  return s;
}

std::map<std::string, std::string> decode(const std::string& s) {
  std::map<std::string, std::string> m;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);) {
    const auto eq = line.find('=');
    if (eq != std::string::npos) m[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return m;
}

// Records in sim.info where in the script the simulation is.
void stamp(const Context& ctx, Simulation& sim, const Track& t, const char* point, int ordinal) {
  sim.info["script"] = ctx.script;
  sim.info["cwd"] = ctx.cwd;
  sim.info["overrides"] = encode(ctx.overrides);
  sim.info["simulation"] = std::to_string(t.index);
  sim.info["point"] = point;
  sim.info["ordinal"] = std::to_string(ordinal);
}

bool pending(const Context& ctx, const Track& t) {
  return ctx.resume && !ctx.resumed && t.index == ctx.resume_sim;
}

void restore_pending(Context& ctx, Simulation& sim) {
  checkpoint::restore(sim, *ctx.resume);
  ctx.resumed = true;
  std::fprintf(stderr, "agglo: resumed from %s (%s)\n", ctx.resume->file.c_str(),
               checkpoint::describe(*ctx.resume).c_str());
}

}  // namespace

void note_overrides(lua_State* L, const std::map<std::string, std::string>& overrides) {
  context(L).overrides = overrides;
}

void note_script(lua_State* L, const std::string& path) {
  Context& ctx = context(L);
  std::error_code ec;
  const auto abs = std::filesystem::absolute(path, ec);
  ctx.script = ec ? path : abs.lexically_normal().string();
  const auto cwd = std::filesystem::current_path(ec);
  ctx.cwd = ec ? "" : cwd.string();
}

void note_simulation(lua_State* L, Simulation& sim) {
  Context& ctx = context(L);
  ctx.tracks.erase(&sim);  // a new simulation at the address of a collected one
  track(ctx, sim);
}

uint64_t run_simulation(lua_State* L, Simulation& sim, RunOptions o) {
  Context& ctx = context(L);
  Track& t = track(ctx, sim);
  const int k = ++t.runs;
  stamp(ctx, sim, t, "run", k);
  uint64_t start = sim.scene.step, before = 0;  // steps of this run made before a checkpoint
  if (pending(ctx, t)) {
    if (ctx.resume_point != "run" || k != ctx.resume_ordinal) {
      std::fprintf(stderr, "agglo: resume: skipping run %d of simulation %d (before the checkpoint)\n",
                   k, t.index);
      return 0;
    }
    const checkpoint::Checkpoint& c = *ctx.resume;
    restore_pending(ctx, sim);
    auto it = c.info.find("run.start");
    start = it != c.info.end() ? std::stoull(it->second) : c.run_start;
    before = sim.scene.step - start;
    if (c.run_end) {
      if (c.run_end <= sim.scene.step) return sim.scene.step - start;
      o.steps = c.run_end - sim.scene.step;
      o.time = 0;
    } else {
      o.steps = 0, o.time = 0;
      if (!o.until)
        throw Error("the checkpointed run had no step or time goal and this run has no stop_when",
                    c.file);
    }
  }
  sim.info["run.start"] = std::to_string(start);
  uint64_t done = 0;
  int sig = 0;
  std::optional<checkpoint::Checkpoint> stopped;  // the state a signal stopped the run in
  try {
    checkpoint::SignalGuard guard(sim);
    o.before_finish = [&](Simulation& s) {
      if (guard.signal()) stopped = checkpoint::capture(s);
    };
    done = sim.run(o);
    sig = guard.signal();
  } catch (const std::exception& e) {
    // Keep the failed state for inspection (sim:restore or Python's agglo.Simulation.restore).
    const std::string path = checkpoint::default_path(sim) + ".abort";
    std::string saved = "; its state was written to " + path;
    try {
      checkpoint::write(checkpoint::capture(sim), path);
    } catch (const std::exception& w) {
      saved = "; writing its state failed too: " + std::string(w.what());
    }
    throw Error(e.what() + saved);
  }
  if (sig) {
    const std::string path = checkpoint::default_path(sim);
    checkpoint::Checkpoint c = stopped ? std::move(*stopped) : checkpoint::capture(sim);
    c.run_active = true;  // the interrupted run continues on resume
    checkpoint::write(c, path);
    throw Error(std::string("stopped by ") + checkpoint::signal_name(sig) + " at step " +
                    std::to_string(sim.scene.step) + " (t = " + format_number(sim.scene.time) +
                    " s); checkpoint written to " + path,
                "agglo", "continue with: agglo resume " + path);
  }
  return before + done;
}

std::string save_simulation(lua_State* L, Simulation& sim, const std::string& path) {
  Context& ctx = context(L);
  Track& t = track(ctx, sim);
  if (!sim.current_run().active) {
    const int m = ++t.saves;
    if (pending(ctx, t)) {
      if (ctx.resume_point == "save" && m == ctx.resume_ordinal) restore_pending(ctx, sim);
      return "";
    }
    stamp(ctx, sim, t, "save", m);
  }
  const std::string file = path.empty() ? checkpoint::default_path(sim) : path;
  checkpoint::save(sim, file);
  return file;
}

void restore_simulation(lua_State* L, Simulation& sim, const std::string& path) {
  checkpoint::restore(sim, checkpoint::read(path));
}

namespace {

int resume(int argc, char** argv) {
  if (argc < 3)
    throw Error("missing checkpoint file", "agglo resume",
                "usage: agglo resume CHECKPOINT [key=value ...]");
  std::error_code ec;
  const std::string file = std::filesystem::absolute(argv[2], ec).string();
  auto c = std::make_unique<checkpoint::Checkpoint>(checkpoint::read(ec ? argv[2] : file));
  auto script = c->info.find("script");
  if (script == c->info.end() || script->second.empty())
    throw Error("the checkpoint records no scene script (written from Python or C++?)", c->file,
                "restore it into a composed simulation with sim:restore(path) instead");
  auto overrides = decode(c->info["overrides"]);
  for (int k = 3; k < argc; ++k) {
    const char* eq = std::strchr(argv[k], '=');
    if (!eq || eq == argv[k])
      throw Error("argument '" + std::string(argv[k]) + "' is not key=value", "agglo resume");
    overrides[std::string(argv[k], size_t(eq - argv[k]))] = eq + 1;
  }
  const std::string cwd = c->info["cwd"];
  if (!cwd.empty() && std::filesystem::is_directory(cwd, ec)) std::filesystem::current_path(cwd, ec);
  Interpreter lua(overrides);
  Context& ctx = context(lua.state());
  ctx.resume_sim = std::stoi(c->info["simulation"]);
  ctx.resume_point = c->info["point"];
  ctx.resume_ordinal = std::stoi(c->info["ordinal"]);
  const std::string where = c->info["point"] + " " + c->info["ordinal"] + " of simulation " +
                            c->info["simulation"];
  const std::string path = c->file;
  ctx.resume = std::move(c);
  run_file(lua.state(), script->second);
  if (!ctx.resumed)
    throw Error("the scene never reached the point where the checkpoint was written (" + where + ")",
                path, "was the scene script changed since?");
  for (const auto& name : unused_overrides(lua.state()))
    std::fprintf(stderr, "agglo: warning: override '%s' was never read by the scene (misspelt?)\n",
                 name.c_str());
  return 0;
}

const CommandRegistrar reg{Command{
    "resume", "agglo resume CHECKPOINT [key=value ...]  continue a checkpointed run", resume}};

}  // namespace
}  // namespace agglo::lua
