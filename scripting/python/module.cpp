// The Python module `agglo` (Boost.Python): simulations composed through the same registry as
// the Lua layer (agglo.engine("law.linear_spring", stiffness=50), agglo.call("build.bpca",
// n=100)), Lua scenes run from Python (agglo.run_scene), particles, pairs, contacts,
// fragments and the energy ledger as NumPy arrays (copies), Python callables as Callback
// parameters (e.g. recorder.callback's fn), checkpoints. See docs/python.md.
#include <boost/python.hpp>
#include <boost/python/raw_function.hpp>

#include <algorithm>
#include <cstring>
#include <memory>
#include <numeric>
#include <optional>

#include "core/checkpoint.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"
#include "scripting/lua/bindings.hpp"

namespace bp = boost::python;
using namespace agglo;

namespace {

PyObject* g_error = nullptr;  // agglo.Error

void translate(const Error& e) { PyErr_SetString(g_error, e.what()); }

struct PySim {
  std::shared_ptr<Simulation> sim;
  std::shared_ptr<void> keep;  // e.g. the Lua interpreter whose callbacks the engines hold
};

struct PyEngine {
  std::unique_ptr<Engine> owned;  // until added to a simulation
  Engine* ptr = nullptr;
  std::shared_ptr<Simulation> owner;
};

struct PyParticles {
  ParticlesPtr p;
};

PySim borrowed(Simulation& s) { return PySim{std::shared_ptr<Simulation>(&s, [](Simulation*) {}), {}}; }

// ---- NumPy arrays (built from a bytearray copy: no NumPy headers needed) --------------------

bp::object numpy() { return bp::import("numpy"); }

bp::object array(const void* data, size_t bytes, const char* dtype, bp::tuple shape) {
  bp::object buf(bp::handle<>(PyByteArray_FromStringAndSize(static_cast<const char*>(data), Py_ssize_t(bytes))));
  return numpy().attr("frombuffer")(buf, dtype).attr("reshape")(shape);
}

template <class V>
bp::object vec3s(const V& v) {
  return array(v.data(), v.size() * sizeof(Vec3), "float64", bp::make_tuple(v.size(), 3));
}
template <class V>
bp::object column(const V& v, const char* dtype) {
  return array(v.data(), v.size() * sizeof(v[0]), dtype, bp::make_tuple(v.size()));
}

// A NumPy array (or anything numpy.asarray takes) of n x 3 doubles.
BigVector<Vec3> to_vec3s(bp::object a, size_t n, const char* what) {
  bp::object c = numpy().attr("ascontiguousarray")(a, "float64");
  bp::tuple shape = bp::extract<bp::tuple>(c.attr("shape"));
  if (bp::len(shape) != 2 || bp::extract<size_t>(shape[0])() != n || bp::extract<size_t>(shape[1])() != 3)
    throw Error(std::string(what) + " must have shape (" + std::to_string(n) + ", 3)");
  const std::string bytes = bp::extract<std::string>(c.attr("tobytes")());
  BigVector<Vec3> v(n);
  std::memcpy(static_cast<void*>(v.data()), bytes.data(), bytes.size());
  return v;
}

Vec3 to_vec3(bp::object o, const char* what) {
  if (bp::len(o) != 3) throw Error(std::string(what) + " must have three components");
  return Vec3(bp::extract<double>(o[0]), bp::extract<double>(o[1]), bp::extract<double>(o[2]));
}

// ---- Values and parameters -----------------------------------------------------------------

bp::object to_python(const Value& v) {
  return std::visit(
      [](const auto& x) -> bp::object {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::monostate>) return bp::object();
        else if constexpr (std::is_same_v<T, bool>) return bp::object(x);
        else if constexpr (std::is_same_v<T, double>) {
          if (x == std::floor(x) && std::abs(x) < 9007199254740992.0) return bp::object((long long)x);
          return bp::object(x);
        } else if constexpr (std::is_same_v<T, std::string>) return bp::object(x);
        else if constexpr (std::is_same_v<T, Array>) {
          bp::list l;
          for (const auto& e : x) l.append(to_python(e));
          return l;
        } else {
          bp::dict d;
          for (const auto& [k, e] : x) d[k] = to_python(e);
          return d;
        }
      },
      v.data);
}

Callback make_callback(bp::object fn) {
  return [fn](Simulation& s) { fn(borrowed(s)); };
}

ParamValue to_param(bp::object v, const std::string& name) {
  PyObject* o = v.ptr();
  if (PyBool_Check(o)) return bool(o == Py_True);
  if (PyLong_Check(o) || PyFloat_Check(o)) return bp::extract<double>(v)();
  if (PyUnicode_Check(o)) return std::string(bp::extract<std::string>(v)());
  bp::extract<PyParticles&> parts(v);
  if (parts.check()) return parts().p;
  if (PyCallable_Check(o)) return make_callback(v);
  bp::extract<double> number(v);  // NumPy scalars
  if (number.check()) return number();
  throw Error("parameter '" + name + "' cannot be a " +
              std::string(bp::extract<std::string>(v.attr("__class__").attr("__name__"))));
}

// Keyword arguments as parameters. A dict-valued `material` is a bag of defaults: its keys
// that the plugin declares are used unless given explicitly (as in Lua).
std::map<std::string, ParamValue> read_params(bp::dict kw, const ParamSpecs& specs) {
  std::map<std::string, ParamValue> out;
  auto declared = [&](const std::string& n) {
    return std::any_of(specs.begin(), specs.end(), [&](const ParamSpec& s) { return s.name == n; });
  };
  bp::list items = kw.items();
  for (long k = 0; k < bp::len(items); ++k) {
    const std::string key = bp::extract<std::string>(items[k][0]);
    bp::object val = items[k][1];
    if (key == "material" && PyDict_Check(val.ptr()) && !declared("material")) {
      bp::list inner = bp::dict(val).items();
      for (long q = 0; q < bp::len(inner); ++q) {
        const std::string ik = bp::extract<std::string>(inner[q][0]);
        if (declared(ik) && !kw.has_key(ik)) out.emplace(ik, to_param(inner[q][1], ik));
      }
    } else {
      out[key] = to_param(val, key);
    }
  }
  return out;
}

// ---- Module functions ------------------------------------------------------------------------

bp::object engine(bp::tuple args, bp::dict kw) {
  if (bp::len(args) != 1) throw Error("agglo.engine(name, **params) takes one positional argument");
  const std::string name = bp::extract<std::string>(args[0]);
  const EnginePlugin* plugin = Registry::instance().engine(name);
  if (!plugin)
    throw Error("unknown engine plugin '" + name + "'", "agglo.engine",
                "known plugins: " + Registry::instance().known_names());
  auto e = Registry::instance().make_engine(name, read_params(kw, plugin->specs));
  auto box = std::make_shared<PyEngine>();
  box->ptr = e.get();
  box->owned = std::move(e);
  return bp::object(box);
}

bp::object call_plugin(bp::tuple args, bp::dict kw) {
  if (bp::len(args) < 1 || bp::len(args) > 2)
    throw Error("agglo.call(name, [sim,] **params)");
  const std::string name = bp::extract<std::string>(args[0]);
  const FunctionPlugin* plugin = Registry::instance().function(name);
  if (!plugin)
    throw Error("unknown function plugin '" + name + "'", "agglo.call",
                "known plugins: " + Registry::instance().known_names());
  Simulation* sim = nullptr;
  if (bp::len(args) == 2) sim = bp::extract<PySim&>(args[1])().sim.get();
  FunctionResult r = Registry::instance().call(name, read_params(kw, plugin->specs), sim);
  if (auto* p = std::get_if<ParticlesPtr>(&r)) return bp::object(PyParticles{*p});
  return to_python(std::get<Value>(r));
}

bp::object run_scene(bp::tuple args, bp::dict kw) {
  if (bp::len(args) != 1) throw Error("agglo.run_scene(path, **overrides)");
  const std::string path = bp::extract<std::string>(args[0]);
  std::map<std::string, std::string> overrides;
  bp::list items = kw.items();
  for (long k = 0; k < bp::len(items); ++k) {
    bp::object v = items[k][1];
    std::string text = PyBool_Check(v.ptr()) ? (v.ptr() == Py_True ? "true" : "false")
                                             : std::string(bp::extract<std::string>(bp::str(v)));
    overrides[bp::extract<std::string>(items[k][0])] = text;
  }
  auto lua = std::make_shared<lua::Interpreter>(overrides);
  lua_State* L = lua->state();
  lua::run_file(L, path, 1);
  bp::object result;
  if (auto sim = lua::to_simulation(L, -1)) result = bp::object(PySim{sim, lua});
  else result = to_python(lua::to_data(L, -1));
  return result;
}

bp::list plugins() {
  bp::list out;
  auto specs = [](const ParamSpecs& ss) {
    bp::list l;
    for (const auto& s : ss) {
      bp::dict d;
      d["name"] = s.name, d["kind"] = to_string(s.kind), d["unit"] = s.unit, d["doc"] = s.doc;
      d["required"] = s.required, d["valid"] = describe_range(s);
      if (s.kind == ParamKind::String) d["default"] = s.def_text;
      else if (s.kind == ParamKind::Bool) d["default"] = s.def != 0;
      else if (s.kind == ParamKind::Real || s.kind == ParamKind::Integer) d["default"] = s.def;
      l.append(d);
    }
    return l;
  };
  for (const auto& p : Registry::instance().engines()) {
    bp::dict d;
    d["name"] = p.name, d["kind"] = to_string(p.kind), d["doc"] = p.doc, d["params"] = specs(p.specs);
    out.append(d);
  }
  for (const auto& p : Registry::instance().functions()) {
    bp::dict d;
    d["name"] = p.name, d["kind"] = "function", d["doc"] = p.doc, d["params"] = specs(p.specs);
    out.append(d);
  }
  return out;
}

bp::dict checkpoint_info(const std::string& path) {
  const auto c = checkpoint::read(path);
  bp::dict d, header, info;
  for (const auto& [k, v] : c.header) header[k] = v;
  for (const auto& [k, v] : c.info) info[k] = v;
  d["header"] = header, d["info"] = info;
  d["step"] = c.step, d["time"] = c.time, d["dt"] = c.dt, d["n"] = c.particle_count();
  bp::list engines;
  for (const auto& e : c.engines) engines.append(e.name);
  d["engines"] = engines;
  d["run_active"] = c.run_active, d["run_end"] = c.run_end;
  return d;
}

// ---- Simulation ---------------------------------------------------------------------------------

std::shared_ptr<PySim> new_sim(double dt, unsigned long long seed, bool allow_unstable_dt) {
  auto s = std::make_shared<PySim>();
  s->sim = std::make_shared<Simulation>();
  s->sim->scene.dt = dt;
  s->sim->scene.rng.seed(seed);
  s->sim->allow_unstable_dt = allow_unstable_dt;
  return s;
}

Simulation& S(PySim& s) { return *s.sim; }

bp::object sim_add(PySim& s, bp::object e) {
  PyEngine& box = bp::extract<PyEngine&>(e);
  if (!box.owned) throw Error("engine " + box.ptr->name() + " was already added to a simulation");
  s.sim->add(std::move(box.owned));
  box.owner = s.sim;
  return e;
}

size_t sim_add_sphere(PySim& s, bp::object pos, double radius, double density, bp::object vel,
                      bp::object angvel, int group) {
  if (!(radius > 0)) throw Error("radius must be > 0 m", "add_sphere");
  if (!(density > 0)) throw Error("density must be > 0 kg/m^3", "add_sphere");
  auto& p = S(s).scene.particles;
  const size_t i = p.add_sphere(to_vec3(pos, "pos"), radius, density, group);
  if (!vel.is_none()) p.vel[i] = to_vec3(vel, "vel");
  if (!angvel.is_none()) p.angvel[i] = to_vec3(angvel, "angvel");
  return i;
}

void sim_add_particles(PySim& s, const PyParticles& p) { S(s).scene.particles.append(*p.p); }

uint64_t sim_run(PySim& s, uint64_t steps, double time, bp::object stop_when, bool progress) {
  Simulation& sim = S(s);
  RunOptions o;
  o.steps = steps, o.time = time, o.progress = progress;
  if (!stop_when.is_none()) o.until = [stop_when](Simulation& x) { return bool(stop_when(borrowed(x))); };
  uint64_t done = 0;
  int sig = 0;
  std::optional<checkpoint::Checkpoint> stopped;  // the state a signal stopped the run in
  {
    // Ctrl-C (or SIGTERM) stops the run after the current step and writes a checkpoint.
    checkpoint::SignalGuard guard(sim);
    o.before_finish = [&](Simulation& x) {
      if (guard.signal()) stopped = checkpoint::capture(x);
    };
    done = sim.run(o);
    sig = guard.signal();
  }
  if (sig) {
    const std::string path = checkpoint::default_path(sim);
    checkpoint::Checkpoint c = stopped ? std::move(*stopped) : checkpoint::capture(sim);
    c.run_active = true;
    checkpoint::write(c, path);
    throw Error(std::string("stopped by ") + checkpoint::signal_name(sig) + " at step " +
                    std::to_string(sim.scene.step) + "; checkpoint written to " + path,
                "agglo", "continue with sim.restore(path) on the same composition");
  }
  return done;
}

bp::dict sim_energy(PySim& s) {
  Simulation& sim = S(s);
  sim.measure_energy();
  bp::dict d;
  for (const auto& c : sim.scene.energy.channels()) d[c.name] = c.value;
  for (auto k : {EnergyKind::Kinetic, EnergyKind::Stored, EnergyKind::Dissipated})
    d[to_string(k)] = sim.scene.energy.total(k);
  d["total"] = sim.scene.energy.total();
  return d;
}

// The ledger as arrays: names and kinds (lists of str) and values (float64), measured now.
bp::dict sim_ledger(PySim& s) {
  Simulation& sim = S(s);
  sim.measure_energy();
  bp::list names, kinds;
  std::vector<double> values;
  for (const auto& c : sim.scene.energy.channels()) {
    names.append(c.name), kinds.append(to_string(c.kind)), values.push_back(c.value);
  }
  bp::dict d;
  d["names"] = names, d["kinds"] = kinds, d["values"] = column(values, "float64");
  return d;
}

bp::dict sim_pairs(PySim& s) {
  const auto& pairs = S(s).scene.pairs;
  bp::dict d;
  d["first"] = column(pairs.first, "uint32");
  d["second"] = column(pairs.second, "uint32");
  d["bonded"] = column(pairs.bonded, "bool");
  return d;
}

bp::object sim_contacts(PySim& s) {
  const auto& pairs = S(s).scene.pairs;
  std::vector<uint32_t> ij;
  for (size_t k = 0; k < pairs.size(); ++k)
    if (pairs.bonded[k]) ij.push_back(pairs.first[k]), ij.push_back(pairs.second[k]);
  return array(ij.data(), ij.size() * sizeof(uint32_t), "uint32", bp::make_tuple(ij.size() / 2, 2));
}

// Per particle: the fragment (connected component of the bonded contacts) it belongs to,
// numbered by decreasing size (0: the largest; ties by lowest particle index).
bp::object sim_fragment_ids(PySim& s) {
  const auto& sc = S(s).scene;
  const size_t n = sc.particles.size();
  std::vector<uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (size_t k = 0; k < sc.pairs.size(); ++k)
    if (sc.pairs.bonded[k]) {
      const uint32_t a = find(sc.pairs.first[k]), b = find(sc.pairs.second[k]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::vector<size_t> size(n, 0);
  for (size_t i = 0; i < n; ++i) ++size[find(uint32_t(i))];
  std::vector<uint32_t> roots;
  for (size_t i = 0; i < n; ++i)
    if (find(uint32_t(i)) == i) roots.push_back(uint32_t(i));
  std::stable_sort(roots.begin(), roots.end(), [&](uint32_t a, uint32_t b) { return size[a] > size[b]; });
  std::vector<int32_t> label(n, -1), ids(n);
  for (size_t r = 0; r < roots.size(); ++r) label[roots[r]] = int32_t(r);
  for (size_t i = 0; i < n; ++i) ids[i] = label[find(uint32_t(i))];
  return column(ids, "int32");
}

bp::object sim_fragments(bp::tuple args, bp::dict kw) {
  bp::tuple rest = bp::make_tuple(bp::str("analysis.fragments"), bp::object(args[0]));
  bp::object r = call_plugin(rest, kw);
  bp::dict d = bp::extract<bp::dict>(r);
  d["sizes"] = numpy().attr("asarray")(bp::object(d["sizes"]), "int64");
  return d;
}

bp::object sim_find(PySim& s, const std::string& name) {
  Engine* e = S(s).find(name);
  if (!e) return bp::object();
  auto box = std::make_shared<PyEngine>();
  box->ptr = e, box->owner = s.sim;
  return bp::object(box);
}

bp::list sim_engines(PySim& s) {
  bp::list l;
  for (const auto& e : S(s).engines()) l.append(e->name());
  return l;
}

std::string sim_save(PySim& s, const std::string& path) {
  const std::string file = path.empty() ? checkpoint::default_path(S(s)) : path;
  checkpoint::save(S(s), file);
  return file;
}

void sim_restore(PySim& s, const std::string& path) { checkpoint::restore(S(s), checkpoint::read(path)); }

#define FIELD_GET(fn, expr) \
  bp::object fn(PySim& s) { const auto& p = S(s).scene.particles; return expr; }
FIELD_GET(get_pos, vec3s(p.pos))
FIELD_GET(get_vel, vec3s(p.vel))
FIELD_GET(get_angvel, vec3s(p.angvel))
FIELD_GET(get_force, vec3s(p.force))
FIELD_GET(get_torque, vec3s(p.torque))
FIELD_GET(get_radius, column(p.radius, "float64"))
FIELD_GET(get_mass, column(p.mass, "float64"))
FIELD_GET(get_inertia, column(p.inertia, "float64"))
FIELD_GET(get_group, column(p.group, "int32"))
FIELD_GET(get_material, column(p.material, "int32"))
#undef FIELD_GET

bp::object get_orient(PySim& s) {
  const auto& q = S(s).scene.particles.orient;
  std::vector<double> wxyz(4 * q.size());
  for (size_t i = 0; i < q.size(); ++i)
    wxyz[4 * i] = q[i].w(), wxyz[4 * i + 1] = q[i].x(), wxyz[4 * i + 2] = q[i].y(), wxyz[4 * i + 3] = q[i].z();
  return array(wxyz.data(), wxyz.size() * sizeof(double), "float64", bp::make_tuple(q.size(), 4));
}

void set_pos(PySim& s, bp::object a) { auto& p = S(s).scene.particles; p.pos = to_vec3s(a, p.size(), "positions"); }
void set_vel(PySim& s, bp::object a) { auto& p = S(s).scene.particles; p.vel = to_vec3s(a, p.size(), "velocities"); }
void set_angvel(PySim& s, bp::object a) {
  auto& p = S(s).scene.particles;
  p.angvel = to_vec3s(a, p.size(), "angular_velocities");
}

double get_time(PySim& s) { return S(s).scene.time; }
uint64_t get_step(PySim& s) { return S(s).scene.step; }
double get_dt(PySim& s) { return S(s).scene.dt; }
void set_dt(PySim& s, double dt) { S(s).scene.dt = dt; }
size_t get_n(PySim& s) { return S(s).scene.particles.size(); }
size_t get_n_contacts(PySim& s) { return S(s).scene.pairs.bonded_count(); }
void sim_step_once(PySim& s) { S(s).step(); }
void sim_stop(PySim& s) { S(s).request_stop(); }
double sim_stable_dt(PySim& s) { return S(s).stable_dt_limit(); }

// ---- Engines and particle sets ------------------------------------------------------------------

std::string engine_name(PyEngine& e) { return e.ptr->name(); }
std::string engine_kind(PyEngine& e) { return to_string(e.ptr->kind()); }
bp::dict engine_params(PyEngine& e) {
  bp::dict d;
  for (const auto& [k, v] : e.ptr->params().values()) {
    std::visit(
        [&](const auto& x) {
          using T = std::decay_t<decltype(x)>;
          if constexpr (std::is_same_v<T, double> || std::is_same_v<T, bool> || std::is_same_v<T, std::string>)
            d[k] = x;
          else if constexpr (std::is_same_v<T, Callback>)
            d[k] = bp::str("<function>");
          else
            d[k] = bp::str("<particles>");
        },
        v);
  }
  return d;
}
std::string engine_repr(PyEngine& e) { return "<agglo engine " + e.ptr->name() + ">"; }

size_t parts_n(PyParticles& p) { return p.p->size(); }
double parts_mass(PyParticles& p) { return p.p->total_mass(); }
bp::object parts_pos(PyParticles& p) { return vec3s(p.p->pos); }
bp::object parts_vel(PyParticles& p) { return vec3s(p.p->vel); }
bp::object parts_radius(PyParticles& p) { return column(p.p->radius, "float64"); }
bp::object parts_group(PyParticles& p) { return column(p.p->group, "int32"); }
std::shared_ptr<PyParticles> new_particles() { return std::make_shared<PyParticles>(PyParticles{std::make_shared<Particles>()}); }

}  // namespace

BOOST_PYTHON_MODULE(agglo) {
  using namespace bp;
  docstring_options doc(true, true, false);
  scope().attr("__doc__") =
      "agglo: scriptable DEM for cohesive granular matter. Engines and functions come from the "
      "plugin registry: agglo.engine(name, **params), agglo.call(name, [sim,] **params); "
      "agglo.run_scene(path, **overrides) runs a Lua scene. Arrays are NumPy copies; particle "
      "indices are 0-based. See docs/python.md.";
  scope().attr("version") = AGGLO_VERSION;
  g_error = PyErr_NewException(const_cast<char*>("agglo.Error"), PyExc_RuntimeError, nullptr);
  scope().attr("Error") = handle<>(borrowed(g_error));
  register_exception_translator<Error>(&translate);

  // engine(name, **params) -> Engine: a new engine of a registered plugin.
  def("engine", raw_function(&engine, 1));
  // call(name, [sim,] **params): a function plugin (build.*, io.*, analysis.*); returns a
  // ParticleSet or a dict.
  def("call", raw_function(&call_plugin, 1));
  // run_scene(path, **overrides): runs a Lua scene (overrides reach it as arg.key); returns
  // what the script returns (a Simulation, a table as dict, or None).
  def("run_scene", raw_function(&run_scene, 1));
  def("plugins", &plugins, "every registered plugin with its parameter specs");
  def("checkpoint_info", &checkpoint_info, arg("path"),
      "validates a checkpoint file and returns its header, info, step, time, engines");

  class_<PyEngine, std::shared_ptr<PyEngine>, boost::noncopyable>("Engine", no_init)
      .add_property("name", &engine_name)
      .add_property("kind", &engine_kind)
      .add_property("params", &engine_params)
      .def("__repr__", &engine_repr);

  class_<PyParticles, std::shared_ptr<PyParticles>>("ParticleSet", no_init)
      .def("__init__", make_constructor(&new_particles))
      .add_property("n", &parts_n)
      .def("__len__", &parts_n)
      .add_property("mass", &parts_mass)
      .add_property("positions", &parts_pos)
      .add_property("velocities", &parts_vel)
      .add_property("radii", &parts_radius)
      .add_property("groups", &parts_group);

  class_<PySim, std::shared_ptr<PySim>> sim_class("Simulation", no_init);
  // analysis.fragments on this simulation (sizes as an int64 array).
  sim_class.setattr("fragments", raw_function(&sim_fragments, 1));
  sim_class
      .def("__init__", make_constructor(&new_sim, default_call_policies(),
                                        (arg("dt") = 0.0, arg("seed") = 0ull,
                                         arg("allow_unstable_dt") = false)))
      .def("add", &sim_add, "appends an engine (order: collider, law, integrator, recorders)")
      .def("add_sphere", &sim_add_sphere,
           (arg("self"), arg("pos"), arg("radius"), arg("density"), arg("vel") = object(),
            arg("angvel") = object(), arg("group") = 0),
           "adds one sphere; returns its (0-based) index")
      .def("add_particles", &sim_add_particles)
      .def("run", &sim_run,
           (arg("self"), arg("steps") = 0ull, arg("time") = 0.0, arg("stop_when") = object(),
            arg("progress") = false),
           "runs steps, a duration, or until stop_when(sim) is true; returns the steps made")
      .def("step_once", &sim_step_once)
      .def("stop", &sim_stop)
      .def("stable_dt", &sim_stable_dt)
      .def("energy", &sim_energy, "the ledger channels (J) plus kinetic, stored, dissipated, total")
      .def("ledger", &sim_ledger, "the ledger as {'names', 'kinds', 'values' (float64 array)}")
      .def("pairs", &sim_pairs, "the pair table: {'first', 'second' (uint32), 'bonded' (bool)}")
      .def("contacts", &sim_contacts, "bonded pairs as an (m, 2) uint32 array")
      .def("fragment_ids", &sim_fragment_ids, "per-particle fragment number (0: largest)")
      .def("find", &sim_find, "the first engine of that plugin name, or None")
      .add_property("engines", &sim_engines)
      .def("save", &sim_save, (arg("self"), arg("path") = std::string()),
           "writes a checkpoint; returns its path")
      .def("restore", &sim_restore, "restores a checkpoint into this (identically composed) simulation")
      .add_property("time", &get_time)
      .add_property("step", &get_step)
      .add_property("dt", &get_dt, &set_dt)
      .add_property("n", &get_n)
      .add_property("n_contacts", &get_n_contacts)
      .add_property("positions", &get_pos, &set_pos)
      .add_property("velocities", &get_vel, &set_vel)
      .add_property("angular_velocities", &get_angvel, &set_angvel)
      .add_property("forces", &get_force)
      .add_property("torques", &get_torque)
      .add_property("orientations", &get_orient)
      .add_property("radii", &get_radius)
      .add_property("masses", &get_mass)
      .add_property("inertia", &get_inertia)
      .add_property("groups", &get_group)
      .add_property("materials", &get_material);
}
