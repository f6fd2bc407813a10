#include "scripting/lua/bindings.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <set>

#include "core/atomic_file.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"
#include "scripting/lua/checkpoint.hpp"
#include "scripting/lua/lua_api.hpp"

namespace agglo::lua {
namespace {

constexpr const char* kSim = "agglo.Simulation";
constexpr const char* kParticles = "agglo.Particles";
constexpr const char* kEngine = "agglo.Engine";
constexpr const char* kSimIndex = "agglo.simulations";  // weak table: Simulation* -> userdata

struct SimBox { std::shared_ptr<Simulation> sim; };
struct ParticlesBox { ParticlesPtr p; };
struct EngineBox {
  std::unique_ptr<Engine> owned;  // until added to a simulation
  Engine* ptr = nullptr;
  std::shared_ptr<Simulation> owner;  // keeps ptr valid once added
};

template <class T, class... A>
T* new_box(lua_State* L, const char* meta, A&&... a) {
  void* mem = lua_newuserdatauv(L, sizeof(T), 0);
  T* box = new (mem) T{std::forward<A>(a)...};
  luaL_setmetatable(L, meta);
  return box;
}

template <class T>
T* to_box(lua_State* L, int idx, const char* meta) {
  return static_cast<T*>(luaL_testudata(L, idx, meta));
}

template <class T>
T& check_box(lua_State* L, int idx, const char* meta, const char* what) {
  T* b = to_box<T>(L, idx, meta);
  if (!b) throw Error(std::string(what) + " expected, got " + luaL_typename(L, idx));
  return *b;
}

template <class T>
int gc_box(lua_State* L) {
  for (const char* m : {kSim, kParticles, kEngine})
    if (T* b = to_box<T>(L, 1, m)) b->~T();
  return 0;
}

Simulation& check_sim(lua_State* L, int idx = 1) {
  return *check_box<SimBox>(L, idx, kSim, "simulation").sim;
}

// ---- Values ---------------------------------------------------------------------------

void push_value(lua_State* L, const Value& v) {
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::monostate>) lua_pushnil(L);
        else if constexpr (std::is_same_v<T, bool>) lua_pushboolean(L, x);
        else if constexpr (std::is_same_v<T, double>) lua_pushnumber(L, x);
        else if constexpr (std::is_same_v<T, std::string>) lua_pushstring(L, x.c_str());
        else if constexpr (std::is_same_v<T, Array>) {
          lua_createtable(L, int(x.size()), 0);
          for (size_t k = 0; k < x.size(); ++k) push_value(L, x[k]), lua_rawseti(L, -2, lua_Integer(k + 1));
        } else {
          lua_createtable(L, 0, int(x.size()));
          for (const auto& [key, val] : x) push_value(L, val), lua_setfield(L, -2, key.c_str());
        }
      },
      v.data);
}

Value to_value(lua_State* L, int idx, int depth = 0) {
  idx = lua_absindex(L, idx);
  if (depth > 64) throw Error("table nested too deeply (a cycle?)");
  switch (lua_type(L, idx)) {
    case LUA_TNIL: return Value();
    case LUA_TBOOLEAN: return Value(bool(lua_toboolean(L, idx)));
    case LUA_TNUMBER: return Value(double(lua_tonumber(L, idx)));
    case LUA_TSTRING: return Value(std::string(lua_tostring(L, idx)));
    case LUA_TTABLE: {
      const lua_Integer n = lua_Integer(lua_rawlen(L, idx));
      size_t count = 0;
      lua_pushnil(L);
      while (lua_next(L, idx)) ++count, lua_pop(L, 1);
      if (n > 0 && size_t(n) == count) {
        Array a;
        for (lua_Integer k = 1; k <= n; ++k) {
          lua_rawgeti(L, idx, k);
          a.push_back(to_value(L, -1, depth + 1));
          lua_pop(L, 1);
        }
        return a;
      }
      Object o;
      lua_pushnil(L);
      while (lua_next(L, idx)) {
        lua_pushvalue(L, -2);  // copy the key: lua_tostring would change a numeric key in place
        const std::string key = lua_tostring(L, -1) ? lua_tostring(L, -1) : "?";
        lua_pop(L, 1);
        o[key] = to_value(L, -1, depth + 1);
        lua_pop(L, 1);
      }
      return o;
    }
    default: throw Error(std::string("cannot convert a ") + luaL_typename(L, idx) + " to data");
  }
}

// ---- Callbacks and simulations ------------------------------------------------------------

// Pushes the userdata of `sim`, creating a non-owning one for simulations made elsewhere.
void push_sim(lua_State* L, Simulation& sim) {
  lua_getfield(L, LUA_REGISTRYINDEX, kSimIndex);
  lua_rawgetp(L, -1, &sim);
  lua_remove(L, -2);
  if (!lua_isnil(L, -1)) return;
  lua_pop(L, 1);
  new_box<SimBox>(L, kSim, std::shared_ptr<Simulation>(&sim, [](Simulation*) {}));
}

// A Lua function kept alive in the registry for as long as a C++ callback refers to it.
struct FunctionRef {
  lua_State* L;
  int ref;
  std::shared_ptr<bool> alive;
  ~FunctionRef() {
    if (*alive) luaL_unref(L, LUA_REGISTRYINDEX, ref);
  }
};

// One "interpreter is open" flag per lua_State, kept in its extra space, so callbacks that
// outlive the interpreter (held by engines) do not touch a closed state.
std::shared_ptr<bool>& state_alive(lua_State* L) {
  return **static_cast<std::shared_ptr<bool>**>(lua_getextraspace(L));
}

Callback make_callback(lua_State* L, int idx) {
  lua_rawgeti(L, LUA_REGISTRYINDEX, LUA_RIDX_MAINTHREAD);
  lua_State* main = lua_tothread(L, -1);
  lua_pop(L, 1);
  lua_pushvalue(L, idx);
  // Built in place: a temporary FunctionRef would unref the function in its destructor.
  auto fn = std::shared_ptr<FunctionRef>(
      new FunctionRef{main, luaL_ref(L, LUA_REGISTRYINDEX), state_alive(L)});
  return [fn](Simulation& sim) {
    if (!*fn->alive) throw Error("Lua callback called after its interpreter closed");
    lua_State* S = fn->L;
    lua_rawgeti(S, LUA_REGISTRYINDEX, fn->ref);
    push_sim(S, sim);
    protected_call(S, 1, 0);
  };
}

// ---- Parameter tables ---------------------------------------------------------------------

ParamValue to_param(lua_State* L, int idx, const std::string& name) {
  switch (lua_type(L, idx)) {
    case LUA_TNUMBER: return double(lua_tonumber(L, idx));
    case LUA_TBOOLEAN: return bool(lua_toboolean(L, idx));
    case LUA_TSTRING: return std::string(lua_tostring(L, idx));
    case LUA_TFUNCTION: return make_callback(L, idx);
    case LUA_TUSERDATA:
      if (auto* b = to_box<ParticlesBox>(L, idx, kParticles)) return b->p;
      [[fallthrough]];
    default:
      throw Error("parameter '" + name + "' cannot be a " + luaL_typename(L, idx));
  }
}

// Reads a parameter table. A table-valued `material` entry is a bag of defaults: its fields
// that the plugin declares are used unless given explicitly; the others are ignored.
std::map<std::string, ParamValue> read_params(lua_State* L, int idx, const ParamSpecs& specs) {
  std::map<std::string, ParamValue> out;
  if (lua_isnoneornil(L, idx)) return out;
  if (!lua_istable(L, idx)) throw Error("expected a parameter table {name = value, ...}");
  idx = lua_absindex(L, idx);
  auto declared = [&](const std::string& n) {
    for (const auto& s : specs)
      if (s.name == n) return true;
    return false;
  };
  lua_pushnil(L);
  while (lua_next(L, idx)) {
    if (lua_type(L, -2) != LUA_TSTRING) throw Error("parameter names must be strings");
    const std::string key = lua_tostring(L, -2);
    if (key == "material" && lua_istable(L, -1) && !declared("material")) {
      lua_pushnil(L);
      while (lua_next(L, -2)) {
        if (lua_type(L, -2) == LUA_TSTRING && declared(lua_tostring(L, -2)))
          out.emplace(lua_tostring(L, -2), to_param(L, -1, lua_tostring(L, -2)));
        lua_pop(L, 1);
      }
    } else {
      out[key] = to_param(L, -1, key);
    }
    lua_pop(L, 1);
  }
  return out;
}

// ---- Plugin constructors --------------------------------------------------------------------

int make_engine(lua_State* L) {
  const std::string name = lua_tostring(L, lua_upvalueindex(1));
  const EnginePlugin* plugin = Registry::instance().engine(name);
  auto e = Registry::instance().make_engine(name, read_params(L, 1, plugin->specs));
  Engine* raw = e.get();
  new_box<EngineBox>(L, kEngine, std::move(e), raw, nullptr);
  return 1;
}

int call_function(lua_State* L) {
  const std::string name = lua_tostring(L, lua_upvalueindex(1));
  const FunctionPlugin* plugin = Registry::instance().function(name);
  Simulation* sim = nullptr;
  int arg = 1;
  if (auto* b = to_box<SimBox>(L, 1, kSim)) sim = b->sim.get(), arg = 2;
  FunctionResult r = Registry::instance().call(name, read_params(L, arg, plugin->specs), sim);
  if (auto* p = std::get_if<ParticlesPtr>(&r)) {
    new_box<ParticlesBox>(L, kParticles, *p);
  } else {
    push_value(L, std::get<Value>(r));
  }
  return 1;
}

// agglo.<group>.<unknown>: a misspelt plugin name gets the list of known ones, not
// "attempt to call a nil value".
int unknown_plugin(lua_State* L) {
  const std::string group = lua_tostring(L, lua_upvalueindex(1));
  const std::string key = lua_type(L, 2) == LUA_TSTRING ? lua_tostring(L, 2) : "?";
  throw Error("unknown plugin '" + group + "." + key + "'", "",
              "known plugins: " + Registry::instance().known_names());
}

// agglo.<group>.<name> for every plugin "<group>.<name>".
void install_plugins(lua_State* L) {
  auto install = [&](const std::string& full, lua_CFunction fn) {
    const auto dot = full.find('.');
    const std::string group = full.substr(0, dot), name = full.substr(dot + 1);
    if (lua_getfield(L, -1, group.c_str()) != LUA_TTABLE) {
      lua_pop(L, 1);
      lua_newtable(L);
      lua_newtable(L);  // its metatable
      lua_pushstring(L, group.c_str());
      lua_pushcclosure(L, guarded<unknown_plugin>, 1);
      lua_setfield(L, -2, "__index");
      lua_setmetatable(L, -2);
      lua_pushvalue(L, -1);
      lua_setfield(L, -3, group.c_str());
    }
    lua_pushstring(L, full.c_str());
    lua_pushcclosure(L, fn, 1);
    lua_setfield(L, -2, name.c_str());
    lua_pop(L, 1);
  };
  for (const auto& p : Registry::instance().engines()) install(p.name, guarded<make_engine>);
  for (const auto& p : Registry::instance().functions()) install(p.name, guarded<call_function>);
}

// ---- Engine userdata ------------------------------------------------------------------------

int engine_index(lua_State* L) {
  auto& box = check_box<EngineBox>(L, 1, kEngine, "engine");
  const std::string key = check_string(L, 2, "engine field");
  if (key == "name") return lua_pushstring(L, box.ptr->name().c_str()), 1;
  if (key == "kind") return lua_pushstring(L, to_string(box.ptr->kind())), 1;
  const auto& values = box.ptr->params().values();
  auto it = values.find(key);
  if (it == values.end())
    throw Error("engine " + box.ptr->name() + " has no parameter '" + key + "'");
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, double>) lua_pushnumber(L, v);
        else if constexpr (std::is_same_v<T, bool>) lua_pushboolean(L, v);
        else if constexpr (std::is_same_v<T, std::string>) lua_pushstring(L, v.c_str());
        else lua_pushnil(L);
      },
      it->second);
  return 1;
}

// ---- Particle sets ----------------------------------------------------------------------------

int particles_index(lua_State* L) {
  auto& p = *check_box<ParticlesBox>(L, 1, kParticles, "particle set").p;
  const std::string key = check_string(L, 2, "field");
  if (key == "n") return lua_pushinteger(L, lua_Integer(p.size())), 1;
  if (key == "mass") return lua_pushnumber(L, p.total_mass()), 1;
  lua_getmetatable(L, 1);
  lua_getfield(L, -1, key.c_str());
  return 1;
}

int particles_pos(lua_State* L) {
  auto& p = *check_box<ParticlesBox>(L, 1, kParticles, "particle set").p;
  push_vec3(L, p.pos[size_t(check_index(L, 2, long(p.size()), "index"))]);
  return 3;
}

int particles_radius(lua_State* L) {
  auto& p = *check_box<ParticlesBox>(L, 1, kParticles, "particle set").p;
  lua_pushnumber(L, p.radius[size_t(check_index(L, 2, long(p.size()), "index"))]);
  return 1;
}

int new_particles(lua_State* L) {
  new_box<ParticlesBox>(L, kParticles, std::make_shared<Particles>());
  return 1;
}

// ---- Simulation -------------------------------------------------------------------------------

int new_simulation(lua_State* L) {
  auto sim = std::make_shared<Simulation>();
  if (lua_istable(L, 1)) {
    lua_pushnil(L);
    while (lua_next(L, 1)) {
      const std::string key = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
      if (key == "dt") sim->scene.dt = check_number(L, -1, "dt");
      else if (key == "allow_unstable_dt") sim->allow_unstable_dt = lua_toboolean(L, -1);
      else if (key == "seed") sim->scene.rng.seed(uint64_t(check_number(L, -1, "seed")));
      else if (key == "timing") sim->timing = lua_toboolean(L, -1);
      else throw Error("unknown simulation option '" + key + "'", "agglo.simulation",
                       "valid options: dt, allow_unstable_dt, seed, timing");
      lua_pop(L, 1);
    }
  }
  auto* box = new_box<SimBox>(L, kSim, sim);
  note_simulation(L, *sim);
  lua_getfield(L, LUA_REGISTRYINDEX, kSimIndex);
  lua_pushvalue(L, -2);
  lua_rawsetp(L, -2, box->sim.get());
  lua_pop(L, 1);
  return 1;
}

Particles& scene_particles(lua_State* L) { return check_sim(L).scene.particles; }

int sim_add(lua_State* L) {
  Simulation& sim = check_sim(L);
  auto& box = check_box<EngineBox>(L, 2, kEngine, "engine (e.g. agglo.integrator.velocity_verlet{})");
  if (!box.owned) throw Error("engine " + box.ptr->name() + " was already added to a simulation");
  sim.add(std::move(box.owned));
  box.owner = check_box<SimBox>(L, 1, kSim, "simulation").sim;
  lua_pushvalue(L, 2);
  return 1;
}

int sim_add_sphere(lua_State* L) {
  Simulation& sim = check_sim(L);
  if (!lua_istable(L, 2)) throw Error("add_sphere expects {pos = {x,y,z}, radius = r, density = rho, ...}");
  Vec3 pos = Vec3::Zero(), vel = Vec3::Zero(), angvel = Vec3::Zero();
  double radius = 0, density = 0;
  long group = 0;
  lua_pushnil(L);
  while (lua_next(L, 2)) {
    const std::string key = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
    if (key == "pos") pos = check_vec3(L, -1, "pos");
    else if (key == "vel") vel = check_vec3(L, -1, "vel");
    else if (key == "angvel") angvel = check_vec3(L, -1, "angvel");
    else if (key == "radius") radius = check_number(L, -1, "radius");
    else if (key == "density") density = check_number(L, -1, "density");
    else if (key == "group") group = long(check_number(L, -1, "group"));
    else throw Error("unknown sphere field '" + key + "'", "add_sphere",
                     "valid: pos, vel, angvel, radius, density, group");
    lua_pop(L, 1);
  }
  if (!(radius > 0)) throw Error("radius must be > 0 m", "add_sphere");
  if (!(density > 0)) throw Error("density must be > 0 kg/m^3", "add_sphere");
  auto& p = sim.scene.particles;
  const size_t i = p.add_sphere(pos, radius, density, int32_t(group));
  p.vel[i] = vel, p.angvel[i] = angvel;
  lua_pushinteger(L, lua_Integer(i + 1));
  return 1;
}

int sim_add_particles(lua_State* L) {
  Simulation& sim = check_sim(L);
  sim.scene.particles.append(*check_box<ParticlesBox>(L, 2, kParticles, "particle set").p);
  return 0;
}

int sim_particles(lua_State* L) {  // a copy, e.g. for io.write_particles
  new_box<ParticlesBox>(L, kParticles, std::make_shared<Particles>(scene_particles(L)));
  return 1;
}

int sim_run(lua_State* L) {
  Simulation& sim = check_sim(L);
  RunOptions o;
  int until_ref = LUA_NOREF;
  if (!lua_istable(L, 2)) throw Error("run expects {steps = N}, {time = T} or {stop_when = f}");
  lua_pushnil(L);
  while (lua_next(L, 2)) {
    const std::string key = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
    if (key == "steps") {
      const double n = check_number(L, -1, "steps");
      if (n < 0 || n != std::floor(n)) throw Error("steps must be a whole number >= 0", "run");
      o.steps = uint64_t(n);
    } else if (key == "time") {
      o.time = check_number(L, -1, "time");
    } else if (key == "progress") {
      o.progress = lua_toboolean(L, -1);
    } else if (key == "stop_when") {
      if (!lua_isfunction(L, -1)) throw Error("stop_when must be a function(sim) returning true to stop", "run");
      lua_pushvalue(L, -1);
      until_ref = luaL_ref(L, LUA_REGISTRYINDEX);
      o.until = [L, ref = until_ref](Simulation& s) {
        lua_rawgeti(L, LUA_REGISTRYINDEX, ref);
        push_sim(L, s);
        protected_call(L, 1, 1);
        const bool stop = lua_toboolean(L, -1);
        lua_pop(L, 1);
        return stop;
      };
    } else {
      throw Error("unknown run option '" + key + "'", "run", "valid: steps, time, stop_when, progress");
    }
    lua_pop(L, 1);
  }
  uint64_t done = 0;
  std::string failure;
  try {
    done = run_simulation(L, sim, o);
  } catch (const std::exception& e) {
    failure = e.what();
  }
  luaL_unref(L, LUA_REGISTRYINDEX, until_ref);
  if (!failure.empty()) throw Error(failure);
  lua_pushinteger(L, lua_Integer(done));
  return 1;
}

int sim_energy(lua_State* L) {
  Simulation& sim = check_sim(L);
  sim.measure_energy();
  lua_newtable(L);
  for (const auto& c : sim.scene.energy.channels()) {
    lua_pushnumber(L, c.value);
    lua_setfield(L, -2, c.name.c_str());
  }
  for (auto k : {EnergyKind::Kinetic, EnergyKind::Stored, EnergyKind::Dissipated}) {
    lua_pushnumber(L, sim.scene.energy.total(k));
    lua_setfield(L, -2, to_string(k));
  }
  lua_pushnumber(L, sim.scene.energy.total());
  lua_setfield(L, -2, "total");
  return 1;
}

int sim_contacts(lua_State* L) {
  lua_pushinteger(L, lua_Integer(check_sim(L).scene.pairs.bonded_count()));
  return 1;
}

// {{name = engine, seconds = wall time}, ...} in engine order, then particle_pass.
int sim_timings(lua_State* L) {
  const auto t = check_sim(L).timings();
  lua_createtable(L, int(t.size()), 0);
  for (size_t k = 0; k < t.size(); ++k) {
    lua_createtable(L, 0, 2);
    lua_pushstring(L, t[k].name.c_str());
    lua_setfield(L, -2, "name");
    lua_pushnumber(L, t[k].seconds);
    lua_setfield(L, -2, "seconds");
    lua_rawseti(L, -2, lua_Integer(k + 1));
  }
  return 1;
}

int sim_save(lua_State* L) {
  const std::string path = lua_isnoneornil(L, 2) ? "" : check_string(L, 2, "checkpoint path");
  lua_pushstring(L, save_simulation(L, check_sim(L), path).c_str());
  return 1;
}

int sim_restore(lua_State* L) {
  restore_simulation(L, check_sim(L), check_string(L, 2, "checkpoint path"));
  return 0;
}

int sim_stop(lua_State* L) {
  check_sim(L).request_stop();
  return 0;
}

int sim_step(lua_State* L) {
  check_sim(L).step();
  return 0;
}

int sim_stable_dt(lua_State* L) {
  lua_pushnumber(L, check_sim(L).stable_dt_limit());
  return 1;
}

int sim_find(lua_State* L) {
  Simulation& sim = check_sim(L);
  Engine* e = sim.find(check_string(L, 2, "engine name"));
  if (!e) return lua_pushnil(L), 1;
  new_box<EngineBox>(L, kEngine, nullptr, e, check_box<SimBox>(L, 1, kSim, "simulation").sim);
  return 1;
}

// Per-particle vector getters and setters: sim:pos(i) -> x, y, z; sim:set_vel(i, x, y, z).
template <BigVector<Vec3> Particles::*Field>
int get_vec(lua_State* L) {
  auto& p = scene_particles(L);
  push_vec3(L, (p.*Field)[size_t(check_index(L, 2, long(p.size()), "particle index"))]);
  return 3;
}
template <BigVector<Vec3> Particles::*Field>
int set_vec(lua_State* L) {
  auto& p = scene_particles(L);
  const size_t i = size_t(check_index(L, 2, long(p.size()), "particle index"));
  (p.*Field)[i] = Vec3(check_number(L, 3, "x"), check_number(L, 4, "y"), check_number(L, 5, "z"));
  return 0;
}
template <class T, BigVector<T> Particles::*Field>
int get_scalar(lua_State* L) {
  auto& p = scene_particles(L);
  lua_pushnumber(L, double((p.*Field)[size_t(check_index(L, 2, long(p.size()), "particle index"))]));
  return 1;
}

int sim_index(lua_State* L) {
  Simulation& sim = check_sim(L);
  const std::string key = check_string(L, 2, "simulation field");
  if (key == "time") return lua_pushnumber(L, sim.scene.time), 1;
  if (key == "step") return lua_pushinteger(L, lua_Integer(sim.scene.step)), 1;
  if (key == "dt") return lua_pushnumber(L, sim.scene.dt), 1;
  if (key == "n") return lua_pushinteger(L, lua_Integer(sim.scene.particles.size())), 1;
  if (key == "pairs") return lua_pushinteger(L, lua_Integer(sim.scene.pairs.size())), 1;
  lua_getmetatable(L, 1);
  lua_getfield(L, -1, key.c_str());
  if (lua_isnil(L, -1)) throw Error("simulation has no field or method '" + key + "'");
  return 1;
}

int sim_newindex(lua_State* L) {
  Simulation& sim = check_sim(L);
  const std::string key = check_string(L, 2, "simulation field");
  if (key == "dt") sim.scene.dt = check_number(L, 3, "dt");
  else if (key == "allow_unstable_dt") sim.allow_unstable_dt = lua_toboolean(L, 3);
  else if (key == "timing") sim.timing = lua_toboolean(L, 3);
  else throw Error("simulation field '" + key + "' cannot be set", "", "settable: dt, allow_unstable_dt, timing");
  return 0;
}

// ---- Module functions ---------------------------------------------------------------------------

int write_json(lua_State* L) {
  const std::string path = check_string(L, 1, "path");
  write_file_atomic(path, to_json(to_value(L, 2)) + "\n");
  return 0;
}

int write_text(lua_State* L) {
  write_file_atomic(check_string(L, 1, "path"), check_string(L, 2, "text"));
  return 0;
}

int mkdir(lua_State* L) {
  make_directories(check_string(L, 1, "path"));
  return 0;
}

int wall_clock(lua_State* L) {
  using namespace std::chrono;
  lua_pushnumber(L, duration<double>(steady_clock::now().time_since_epoch()).count());
  return 1;
}

void register_methods(lua_State* L, const char* meta, const luaL_Reg* methods) {
  luaL_newmetatable(L, meta);
  luaL_setfuncs(L, methods, 0);
  lua_pop(L, 1);
}

// Overrides: `arg.key` reads are tracked so that a misspelt override can be reported.
int arg_index(lua_State* L) {
  lua_getmetatable(L, 1);
  lua_getfield(L, -1, "values");
  lua_pushvalue(L, 2);
  lua_rawget(L, -2);
  lua_getfield(L, -3, "used");
  lua_pushvalue(L, 2);
  lua_pushboolean(L, 1);
  lua_rawset(L, -3);
  lua_pop(L, 1);
  return 1;
}

}  // namespace

Interpreter::Interpreter(const std::map<std::string, std::string>& overrides) : L(luaL_newstate()) {
  if (!L) throw Error("cannot create the Lua interpreter (out of memory)");
  luaL_openlibs(L);
  *static_cast<std::shared_ptr<bool>**>(lua_getextraspace(L)) =
      new std::shared_ptr<bool>(std::make_shared<bool>(true));
  open_agglo(L, overrides);
}

Interpreter::~Interpreter() {
  auto* alive = *static_cast<std::shared_ptr<bool>**>(lua_getextraspace(L));
  **alive = false;
  lua_close(L);
  delete alive;
}

void open_agglo(lua_State* L, const std::map<std::string, std::string>& overrides) {
  note_overrides(L, overrides);
  lua_newtable(L);  // weak registry of simulation userdata
  lua_newtable(L);
  lua_pushstring(L, "v");
  lua_setfield(L, -2, "__mode");
  lua_setmetatable(L, -2);
  lua_setfield(L, LUA_REGISTRYINDEX, kSimIndex);

  const luaL_Reg sim_methods[] = {
      {"__index", guarded<sim_index>}, {"__newindex", guarded<sim_newindex>},
      {"__gc", gc_box<SimBox>}, {"add", guarded<sim_add>},
      {"add_sphere", guarded<sim_add_sphere>}, {"add_particles", guarded<sim_add_particles>},
      {"particles", guarded<sim_particles>}, {"run", guarded<sim_run>},
      {"step_once", guarded<sim_step>}, {"energy", guarded<sim_energy>},
      {"contacts", guarded<sim_contacts>}, {"stop", guarded<sim_stop>},
      {"timings", guarded<sim_timings>},
      {"stable_dt", guarded<sim_stable_dt>}, {"find", guarded<sim_find>},
      {"save", guarded<sim_save>}, {"restore", guarded<sim_restore>},
      {"pos", guarded<get_vec<&Particles::pos>>}, {"vel", guarded<get_vec<&Particles::vel>>},
      {"angvel", guarded<get_vec<&Particles::angvel>>},
      {"force", guarded<get_vec<&Particles::force>>},
      {"torque", guarded<get_vec<&Particles::torque>>},
      {"set_pos", guarded<set_vec<&Particles::pos>>}, {"set_vel", guarded<set_vec<&Particles::vel>>},
      {"set_angvel", guarded<set_vec<&Particles::angvel>>},
      {"radius", guarded<get_scalar<double, &Particles::radius>>},
      {"mass", guarded<get_scalar<double, &Particles::mass>>},
      {"group", guarded<get_scalar<int32_t, &Particles::group>>},
      {nullptr, nullptr}};
  register_methods(L, kSim, sim_methods);
  const luaL_Reg particle_methods[] = {{"__index", guarded<particles_index>},
                                       {"__gc", gc_box<ParticlesBox>},
                                       {"pos", guarded<particles_pos>},
                                       {"radius", guarded<particles_radius>},
                                       {nullptr, nullptr}};
  register_methods(L, kParticles, particle_methods);
  const luaL_Reg engine_methods[] = {
      {"__index", guarded<engine_index>}, {"__gc", gc_box<EngineBox>}, {nullptr, nullptr}};
  register_methods(L, kEngine, engine_methods);

  lua_newtable(L);
  const luaL_Reg module[] = {{"simulation", guarded<new_simulation>},
                             {"particles", guarded<new_particles>},
                             {"write_json", guarded<write_json>},
                             {"write_text", guarded<write_text>},
                             {"mkdir", guarded<mkdir>},
                             {"clock", guarded<wall_clock>},
                             {nullptr, nullptr}};
  luaL_setfuncs(L, module, 0);
  lua_pushstring(L, AGGLO_VERSION);
  lua_setfield(L, -2, "version");
  install_plugins(L);
  lua_setglobal(L, "agglo");

  // arg: overrides as a read-tracking proxy; numbers and booleans parsed.
  lua_newtable(L);           // proxy
  lua_newtable(L);           // metatable
  lua_newtable(L);           // values
  for (const auto& [key, text] : overrides) {
    char* end = nullptr;
    const double x = std::strtod(text.c_str(), &end);
    if (!text.empty() && end && *end == '\0') lua_pushnumber(L, x);
    else if (text == "true" || text == "false") lua_pushboolean(L, text == "true");
    else lua_pushstring(L, text.c_str());
    lua_setfield(L, -2, key.c_str());
  }
  lua_setfield(L, -2, "values");
  lua_newtable(L);
  lua_setfield(L, -2, "used");
  lua_pushcfunction(L, arg_index);
  lua_setfield(L, -2, "__index");
  lua_setmetatable(L, -2);
  lua_setglobal(L, "arg");
}

std::vector<std::string> unused_overrides(lua_State* L) {
  std::vector<std::string> unused;
  lua_getglobal(L, "arg");
  if (!lua_getmetatable(L, -1)) return lua_pop(L, 1), unused;
  lua_getfield(L, -1, "values");
  lua_getfield(L, -2, "used");
  lua_pushnil(L);
  while (lua_next(L, -3)) {
    lua_pop(L, 1);
    lua_pushvalue(L, -1);
    lua_rawget(L, -3);
    if (lua_isnil(L, -1)) unused.push_back(lua_tostring(L, -2));
    lua_pop(L, 1);
  }
  lua_pop(L, 4);
  return unused;
}

std::shared_ptr<Simulation> to_simulation(lua_State* L, int idx) {
  auto* b = to_box<SimBox>(L, idx, kSim);
  return b ? b->sim : nullptr;
}

Value to_data(lua_State* L, int idx) { return to_value(L, idx); }

void run_file(lua_State* L, const std::string& path, int nresults) {
  // Scenes may require() modules next to them or in their lib/ folder.
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash);
  lua_getglobal(L, "package");
  lua_getfield(L, -1, "path");
  const std::string search = dir + "/?.lua;" + dir + "/lib/?.lua;" + lua_tostring(L, -1);
  lua_pop(L, 1);
  lua_pushstring(L, search.c_str());
  lua_setfield(L, -2, "path");
  lua_pop(L, 1);
  note_script(L, path);
  if (luaL_loadfile(L, path.c_str()) != LUA_OK) {
    std::string msg = lua_tostring(L, -1);
    lua_pop(L, 1);
    throw Error(msg);  // already "file:line: message" (or "cannot open file")
  }
  protected_call(L, 0, nresults);
}

}  // namespace agglo::lua
