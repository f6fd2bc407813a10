#include "core/checkpoint.hpp"

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>

#include <boost/archive/basic_archive.hpp>
#include <boost/serialization/map.hpp>
#include <boost/serialization/string.hpp>
#include <boost/version.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"

namespace agglo::checkpoint {

template <class Ar>
void serialize(Ar& ar, ParamRecord& p, unsigned) {
  ar& p.name& p.kind& p.number& p.text;
}
template <class Ar>
void serialize(Ar& ar, EngineRecord& e, unsigned) {
  ar& e.name& e.kind& e.params& e.state;
}
template <class Ar>
void serialize(Ar& ar, PairStateRecord& s, unsigned) {
  ar& s.key& s.type& s.codec& s.element_size& s.count& s.bytes;
}
template <class Ar>
void serialize(Ar& ar, ChannelRecord& c, unsigned) {
  ar& c.name& c.kind& c.value;
}
template <class Ar>
void serialize(Ar& ar, Checkpoint& c, unsigned) {
  ar& c.info& c.time& c.dt& c.step& c.rng& c.allow_unstable_dt;
  ar& c.pos& c.vel& c.angvel& c.force& c.torque& c.orient& c.radius& c.mass& c.inertia;
  ar& c.material& c.group;
  ar& c.first& c.second& c.bonded& c.pair_states& c.energy& c.engines;
  ar& c.run_active& c.run_start& c.run_end;
}

namespace {

constexpr char kMagic[8] = {'A', 'G', 'G', 'L', 'O', 'C', 'K', 'P'};

uint64_t fnv1a(const std::string& s) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string hex(uint64_t x) {
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", (unsigned long long)x);
  return b;
}

std::string archive_version() { return std::to_string(boost::archive::BOOST_ARCHIVE_VERSION()); }
const char* endianness() { return std::endian::native == std::endian::little ? "little" : "big"; }

template <class V>
void flatten(std::vector<double>& out, const V& v) {
  out.resize(3 * v.size());
  for (size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) out[3 * i + k] = v[i][k];
}
template <class V>
void unflatten(V& v, const std::vector<double>& in) {
  v.resize(in.size() / 3);
  for (size_t i = 0; i < v.size(); ++i) v[i] = Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]);
}

ParamRecord record(const ParamSpec* spec, const std::string& name, const ParamValue& v) {
  ParamRecord r;
  r.name = name;
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, double>) {
          r.kind = int(spec ? spec->kind : ParamKind::Real), r.number = x;
        } else if constexpr (std::is_same_v<T, bool>) {
          r.kind = int(ParamKind::Bool), r.number = x;
        } else if constexpr (std::is_same_v<T, std::string>) {
          r.kind = int(ParamKind::String), r.text = x;
        } else if constexpr (std::is_same_v<T, Callback>) {
          r.kind = int(ParamKind::Callback), r.text = x ? "given" : "none";
        } else {
          r.kind = int(ParamKind::Particles), r.number = x ? double(x->size()) : 0;
        }
      },
      v);
  return r;
}

std::string show(const ParamRecord& p) {
  switch (ParamKind(p.kind)) {
    case ParamKind::Bool: return p.name + "=" + (p.number != 0 ? "true" : "false");
    case ParamKind::String: return p.name + "=\"" + p.text + "\"";
    case ParamKind::Callback: return p.name + "=<function>";
    case ParamKind::Particles: return p.name + "=<" + format_number(p.number) + " particles>";
    default: {
      char b[40];
      std::snprintf(b, sizeof b, "%.17g", p.number);
      return p.name + "=" + b;
    }
  }
}

std::string show(const EngineRecord& e) {
  std::string s = e.name + "{";
  for (size_t k = 0; k < e.params.size(); ++k) s += (k ? ", " : "") + show(e.params[k]);
  return s + "}";
}

bool same(const ParamRecord& a, const ParamRecord& b) {
  if (a.name != b.name || a.kind != b.kind) return false;
  switch (ParamKind(a.kind)) {
    case ParamKind::String:
    case ParamKind::Callback: return a.text == b.text;
    default: return std::memcmp(&a.number, &b.number, sizeof(double)) == 0 || a.number == b.number;
  }
}

EngineRecord record(const Engine& e) {
  EngineRecord r;
  r.name = e.name();
  r.kind = int(e.kind());
  for (const auto& [name, v] : e.params().values()) {
    const ParamSpec* spec = nullptr;
    for (const auto& s : e.params().specs())
      if (s.name == name) spec = &s;
    r.params.push_back(record(spec, name, v));
  }
  r.state = e.save_state();
  return r;
}

// The saved scene over whatever is in `sim` now (engines untouched).
void put_back(Simulation& sim, const Checkpoint& c, bool strict_states) {
  auto& sc = sim.scene;
  auto& p = sc.particles;
  unflatten(p.pos, c.pos), unflatten(p.vel, c.vel), unflatten(p.angvel, c.angvel);
  unflatten(p.force, c.force), unflatten(p.torque, c.torque);
  p.orient.resize(c.orient.size() / 4);
  for (size_t i = 0; i < p.orient.size(); ++i)
    p.orient[i] = Quat(c.orient[4 * i], c.orient[4 * i + 1], c.orient[4 * i + 2], c.orient[4 * i + 3]);
  auto copy = [](auto& to, const auto& from) { to.assign(from.begin(), from.end()); };
  copy(p.radius, c.radius), copy(p.mass, c.mass), copy(p.inertia, c.inertia);
  copy(p.material, c.material), copy(p.group, c.group);
  sc.pairs.restore(c.first, c.second, c.bonded, p.size());
  for (const auto& rec : c.pair_states) {
    auto it = sc.pairs.states().find(rec.key);
    if (it == sc.pairs.states().end()) {
      if (strict_states)
        throw Error("pair state '" + rec.key + "' is not used by any engine of this simulation",
                    c.file, "the scene must compose the same engines as the run that was saved");
      continue;
    }
    PairStateBase& st = *it->second;
    if (rec.type != st.type().name() || rec.element_size != st.element_size())
      throw Error("pair state '" + rec.key + "' has type " + rec.type + " (" +
                      std::to_string(rec.element_size) + " bytes) in the checkpoint but " +
                      st.type().name() + " (" + std::to_string(st.element_size()) +
                      " bytes) in this build",
                  c.file, "a law's per-contact state changed: resume with the build that wrote it");
    st.load(rec.bytes, size_t(rec.count));
  }
  auto& ledger = sc.energy;
  for (const auto& ch : c.energy) {
    const size_t id = ledger.channel(ch.name, EnergyKind(ch.kind));
    ledger.set(id, ch.value);
  }
  for (auto& ch : ledger.channels()) {
    bool saved = false;
    for (const auto& s : c.energy) saved = saved || s.name == ch.name;
    if (!saved) ch.value = 0;
  }
  sc.time = c.time, sc.dt = c.dt, sc.step = c.step;
  std::istringstream rng(c.rng);
  rng >> sc.rng;
  if (!rng) throw Error("random-number state cannot be read", c.file);
  sim.allow_unstable_dt = c.allow_unstable_dt;
}

// Whether engine e (whose record is `now`) has the parameters recorded in `then`. A parameter
// that the checkpoint does not name was added to the plugin after it was written: it matches
// if it has its default value, so that a run resumes across such an upgrade (with the value
// the writing agglo used).
bool same_parameters(const Engine& e, const EngineRecord& now, const EngineRecord& then) {
  auto find = [](const EngineRecord& r, const std::string& name) -> const ParamRecord* {
    for (const auto& p : r.params)
      if (p.name == name) return &p;
    return nullptr;
  };
  for (const auto& p : then.params) {
    const ParamRecord* q = find(now, p.name);
    if (!q || !same(*q, p)) return false;
  }
  for (const auto& p : now.params) {
    if (find(then, p.name)) continue;
    const ParamSpec* spec = nullptr;
    for (const auto& s : e.params().specs())
      if (s.name == p.name) spec = &s;
    if (!spec || spec->required) return false;
    ParamValue def;
    switch (spec->kind) {
      case ParamKind::Bool: def = spec->def != 0; break;
      case ParamKind::String: def = spec->def_text; break;
      case ParamKind::Callback:
      case ParamKind::Particles: return false;
      default: def = spec->def;
    }
    if (!same(p, record(spec, p.name, def))) return false;
  }
  return true;
}

void check_engines(const Simulation& sim, const Checkpoint& c) {
  const auto& engines = sim.engines();
  auto list = [&]() {
    std::string s;
    for (const auto& e : c.engines) s += (s.empty() ? "" : ", ") + e.name;
    return s.empty() ? std::string("none") : s;
  };
  const size_t n = std::min(engines.size(), c.engines.size());
  for (size_t k = 0; k < n; ++k) {
    const EngineRecord now = record(*engines[k]);
    const EngineRecord& then = c.engines[k];
    bool ok = now.name == then.name;
    if (ok && EngineKind(then.kind) != EngineKind::Recorder) ok = same_parameters(*engines[k], now, then);
    if (!ok)
      throw Error("engine " + std::to_string(k + 1) + " is " + show(then) +
                      " in the checkpoint but " + show(now) + " in this simulation",
                  c.file, "resume needs the same engines with the same parameters");
  }
  if (engines.size() != c.engines.size())
    throw Error("the checkpoint has " + std::to_string(c.engines.size()) + " engines (" + list() +
                    ") but this simulation has " + std::to_string(engines.size()),
                c.file, "resume needs the same engines with the same parameters");
}

void check_consistent(const Checkpoint& c) {
  const size_t n = c.radius.size();
  auto need = [&](size_t got, size_t want, const char* what) {
    if (got != want)
      throw Error(std::string("inconsistent particle data (") + what + " has " +
                      std::to_string(got) + " values for " + std::to_string(n) + " particles)",
                  c.file, "the file is damaged");
  };
  need(c.pos.size(), 3 * n, "pos"), need(c.vel.size(), 3 * n, "vel");
  need(c.angvel.size(), 3 * n, "angvel"), need(c.force.size(), 3 * n, "force");
  need(c.torque.size(), 3 * n, "torque"), need(c.orient.size(), 4 * n, "orient");
  need(c.mass.size(), n, "mass"), need(c.inertia.size(), n, "inertia");
  need(c.material.size(), n, "material"), need(c.group.size(), n, "group");
  if (c.first.size() != c.second.size() || c.first.size() != c.bonded.size())
    throw Error("inconsistent pair table", c.file, "the file is damaged");
  for (size_t k = 0; k < c.first.size(); ++k)
    if (c.first[k] >= c.second[k] || c.second[k] >= n)
      throw Error("inconsistent pair table (pair " + std::to_string(k) + ")", c.file,
                  "the file is damaged");
  for (const auto& s : c.pair_states)
    if (s.count != c.first.size())
      throw Error("pair state '" + s.key + "' has " + std::to_string(s.count) + " entries for " +
                      std::to_string(c.first.size()) + " pairs",
                  c.file, "the file is damaged");
}

}  // namespace

Checkpoint capture(const Simulation& sim) {
  Checkpoint c;
  const auto& sc = sim.scene;
  const auto& p = sc.particles;
  c.info = sim.info;
  c.time = sc.time, c.dt = sc.dt, c.step = sc.step;
  std::ostringstream rng;
  rng << sc.rng;
  c.rng = rng.str();
  c.allow_unstable_dt = sim.allow_unstable_dt;
  flatten(c.pos, p.pos), flatten(c.vel, p.vel), flatten(c.angvel, p.angvel);
  flatten(c.force, p.force), flatten(c.torque, p.torque);
  c.orient.resize(4 * p.orient.size());
  for (size_t i = 0; i < p.orient.size(); ++i) {
    const Quat& q = p.orient[i];
    c.orient[4 * i] = q.w(), c.orient[4 * i + 1] = q.x(), c.orient[4 * i + 2] = q.y(),
                 c.orient[4 * i + 3] = q.z();
  }
  auto copy = [](auto& to, const auto& from) { to.assign(from.begin(), from.end()); };
  copy(c.radius, p.radius), copy(c.mass, p.mass), copy(c.inertia, p.inertia);
  copy(c.material, p.material), copy(c.group, p.group);
  copy(c.first, sc.pairs.first), copy(c.second, sc.pairs.second), copy(c.bonded, sc.pairs.bonded);
  for (const auto& [key, st] : sc.pairs.states()) {
    PairStateRecord r;
    r.key = key, r.type = st->type().name(), r.codec = st->codec();
    if (r.codec.empty())
      throw Error("pair state '" + key + "' (type " + r.type + ") cannot be saved", "checkpoint",
                  "make the state type a plain struct of numbers and Eigen vectors, or give it "
                  "a Boost.Serialization serialize() member");
    r.element_size = st->element_size();
    // A state array is sized lazily by PairList::state<T>(): a shorter one is all defaults.
    if (st->count() != sc.pairs.size())
      throw Error("pair state '" + key + "' has " + std::to_string(st->count()) + " entries for " +
                      std::to_string(sc.pairs.size()) + " pairs",
                  "checkpoint", "save between steps, after the laws have run");
    r.count = st->count();
    st->save(r.bytes);
    c.pair_states.push_back(std::move(r));
  }
  for (const auto& ch : sc.energy.channels()) c.energy.push_back({ch.name, int(ch.kind), ch.value});
  for (const auto& e : sim.engines()) c.engines.push_back(record(*e));
  const auto& run = sim.current_run();
  c.run_active = run.active, c.run_start = run.start_step, c.run_end = run.end_step;
  return c;
}

void write(const Checkpoint& c, const std::string& path) {
  std::ostringstream payload(std::ios::binary);
  {
    boost::archive::binary_oarchive ar(payload, boost::archive::no_header);
    ar << c;
  }
  const std::string body = payload.str();
  std::time_t now = std::time(nullptr);
  char created[32];
  std::strftime(created, sizeof created, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  std::string header = "agglo=" AGGLO_VERSION "\n";
  header += "boost=" BOOST_LIB_VERSION "\n";
  header += "boost_archive=" + archive_version() + "\n";
  header += std::string("endian=") + endianness() + "\n";
  header += "compiler=" __VERSION__ "\n";
  header += std::string("created=") + created + "\n";
  header += "state=" + describe(c) + "\n";
  AtomicFile f(path, std::ios::binary);
  auto& o = f.stream();
  const uint32_t version = kFormatVersion, hlen = uint32_t(header.size());
  const uint64_t plen = body.size(), sum = fnv1a(body);
  o.write(kMagic, sizeof kMagic);
  o.write(reinterpret_cast<const char*>(&version), sizeof version);
  o.write(reinterpret_cast<const char*>(&hlen), sizeof hlen);
  o.write(header.data(), std::streamsize(header.size()));
  o.write(reinterpret_cast<const char*>(&plen), sizeof plen);
  o.write(reinterpret_cast<const char*>(&sum), sizeof sum);
  o.write(body.data(), std::streamsize(body.size()));
  f.commit();
}

void save(Simulation& sim, const std::string& path) {
  // Before its first run a simulation is set up here (its initial forces evaluated), so that
  // the saved state is the one its first step starts from, as after a restore.
  sim.setup();
  write(capture(sim), path);
}

Checkpoint read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open checkpoint: " + std::string(std::strerror(errno)), path);
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const char* hint = "the file is damaged or was not completely copied; use another checkpoint";
  size_t at = 0;
  auto take = [&](void* dst, size_t n, const char* what) {
    if (data.size() - at < n)
      throw Error("truncated checkpoint: the file ends inside the " + std::string(what) + " (" +
                      std::to_string(data.size()) + " bytes)",
                  path, hint);
    std::memcpy(dst, data.data() + at, n);
    at += n;
  };
  if (data.size() < sizeof kMagic) {
    if (data.empty() || std::memcmp(data.data(), kMagic, data.size()) != 0)
      throw Error("not an agglo checkpoint (no AGGLOCKP signature)", path);
  } else if (std::memcmp(data.data(), kMagic, sizeof kMagic) != 0) {
    throw Error("not an agglo checkpoint (no AGGLOCKP signature)", path);
  }
  char magic[8];
  take(magic, sizeof magic, "signature");
  uint32_t version = 0, hlen = 0;
  take(&version, sizeof version, "format version");
  if (version != kFormatVersion)
    throw Error("incompatible checkpoint format version " + std::to_string(version) +
                    " (this agglo " AGGLO_VERSION " reads version " +
                    std::to_string(kFormatVersion) + ")",
                path, "resume it with the agglo version that wrote it");
  take(&hlen, sizeof hlen, "header");
  if (hlen > (1u << 20)) throw Error("corrupt checkpoint: implausible header length", path, hint);
  std::string header(hlen, '\0');
  take(header.data(), hlen, "header");
  Checkpoint c;
  c.file = path;
  std::istringstream lines(header);
  for (std::string line; std::getline(lines, line);) {
    const auto eq = line.find('=');
    if (eq != std::string::npos) c.header[line.substr(0, eq)] = line.substr(eq + 1);
  }
  if (c.header["endian"] != endianness())
    throw Error("checkpoint written on a " + c.header["endian"] + "-endian machine", path,
                "resume it on a machine like the one that wrote it");
  if (c.header["boost_archive"] != archive_version())
    throw Error("checkpoint written with Boost archive version " + c.header["boost_archive"] +
                    " (Boost " + c.header["boost"] + "), this build has version " +
                    archive_version() + " (Boost " BOOST_LIB_VERSION ")",
                path, "resume it with the build that wrote it");
  uint64_t plen = 0, sum = 0;
  take(&plen, sizeof plen, "payload length");
  take(&sum, sizeof sum, "checksum");
  if (data.size() - at < plen)
    throw Error("truncated checkpoint: " + std::to_string(data.size() - at) + " of " +
                    std::to_string(plen) + " payload bytes present",
                path, hint);
  if (data.size() - at > plen)
    throw Error("corrupt checkpoint: " + std::to_string(data.size() - at - plen) +
                    " bytes after the payload",
                path, hint);
  const std::string body = data.substr(at);
  const uint64_t actual = fnv1a(body);
  if (actual != sum)
    throw Error("corrupt checkpoint: checksum mismatch (stored " + hex(sum) + ", computed " +
                    hex(actual) + ")",
                path, hint);
  try {
    std::istringstream s(body, std::ios::binary);
    boost::archive::binary_iarchive ar(s, boost::archive::no_header);
    ar >> c;
  } catch (const std::exception& e) {
    throw Error(std::string("corrupt checkpoint: cannot decode the payload (") + e.what() + ")",
                path, hint);
  }
  c.file = path;
  check_consistent(c);
  return c;
}

void restore(Simulation& sim, const Checkpoint& c) {
  check_engines(sim, c);
  put_back(sim, c, false);
  // Engines that are not set up yet are set up on the restored scene; then colliders and laws
  // evaluate once at the restored instant, so caches such as a law's time of last evaluation
  // are what they were. Their effects on the scene are then undone by putting it back.
  sim.setup();
  auto& p = sim.scene.particles;
  std::fill(p.force.begin(), p.force.end(), Vec3::Zero());
  std::fill(p.torque.begin(), p.torque.end(), Vec3::Zero());
  for (const auto& e : sim.engines())
    if (e->kind() == EngineKind::Collider || e->kind() == EngineKind::Law) e->step(sim);
  put_back(sim, c, true);
  for (size_t k = 0; k < sim.engines().size(); ++k) {
    try {
      sim.engines()[k]->load_state(c.engines[k].state);
    } catch (const Error& e) {
      throw Error("engine " + c.engines[k].name + ": " + e.what(), c.file);
    }
  }
}

std::string default_path(const Simulation& sim) {
  if (const Engine* e = sim.find("recorder.checkpoint")) {
    if (e->params().has("file")) return e->params().text("file");
  }
  return kDefaultFile;
}

std::string describe(const Checkpoint& c) {
  size_t bonded = 0;
  for (auto b : c.bonded) bonded += b;
  return "step " + std::to_string(c.step) + ", t = " + format_number(c.time) + " s, " +
         std::to_string(c.particle_count()) + " particles, " + std::to_string(bonded) + " contacts";
}

// ---- Signals ------------------------------------------------------------------------------

namespace {
volatile std::sig_atomic_t g_signal = 0;
Simulation* volatile g_sim = nullptr;

extern "C" void on_signal(int sig) {
  g_signal = sig;
  if (Simulation* s = g_sim) s->request_stop();
}
}  // namespace

SignalGuard::SignalGuard(Simulation& sim) : previous_(g_sim), previous_signal_(g_signal) {
  g_signal = 0;
  g_sim = &sim;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;  // a second signal kills as usual
  sigaction(SIGTERM, &sa, &old_term_);
  sigaction(SIGINT, &sa, &old_int_);
}

SignalGuard::~SignalGuard() {
  sigaction(SIGTERM, &old_term_, nullptr);
  sigaction(SIGINT, &old_int_, nullptr);
  g_sim = previous_;
  if (!g_signal) g_signal = previous_signal_;
}

int SignalGuard::signal() const { return g_signal; }

const char* signal_name(int sig) {
  switch (sig) {
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    default: return "a signal";
  }
}

}  // namespace agglo::checkpoint
