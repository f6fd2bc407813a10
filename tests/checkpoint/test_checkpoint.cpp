// Checkpoints: bit-identical restart (C++ API and `agglo resume`, also across kill -TERM),
// per-pair state codecs, and the rejection of corrupt, truncated and incompatible files.
#include <catch2/catch.hpp>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include <boost/serialization/string.hpp>
#include <boost/serialization/vector.hpp>

#include "core/checkpoint.hpp"
#include "core/registry.hpp"

namespace fs = std::filesystem;
using namespace agglo;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("agglo_ckpt_" + std::to_string(getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

// A collision of two small BPCA ice aggregates with the adhesive law (or the linear spring).
std::unique_ptr<Simulation> collision(bool adhesive, const std::map<std::string, ParamValue>& collider = {}) {
  auto& reg = Registry::instance();
  auto target = std::get<ParticlesPtr>(reg.call("build.bpca", {{"n", 10.0}, {"seed", 1.0}, {"overlap", 1e-10}}, nullptr));
  auto projectile = std::get<ParticlesPtr>(reg.call("build.bpca", {{"n", 10.0}, {"seed", 2.0}, {"overlap", 1e-10}}, nullptr));
  auto pair = std::get<ParticlesPtr>(reg.call(
      "build.collision",
      {{"target", target}, {"projectile", projectile}, {"v", 30.0}, {"b2", 0.3}, {"gap", 2e-9}},
      nullptr));
  auto sim = std::make_unique<Simulation>();
  sim->scene.dt = 1.3e-11;
  sim->scene.particles.append(*pair);
  sim->add(reg.make_engine("collider.linked_cells", collider));
  if (adhesive) sim->add(reg.make_engine("law.adhesive_friction", {}));
  else sim->add(reg.make_engine("law.linear_spring", {{"stiffness", 50.0}, {"damping", 1e-9}}));
  sim->add(reg.make_engine("integrator.velocity_verlet", {}));
  return sim;
}

void require_identical(const Simulation& a, const Simulation& b) {
  const auto& p = a.scene.particles;
  const auto& q = b.scene.particles;
  REQUIRE(p.size() == q.size());
  REQUIRE(a.scene.step == b.scene.step);
  REQUIRE(std::memcmp(&a.scene.time, &b.scene.time, sizeof(double)) == 0);
  for (size_t i = 0; i < p.size(); ++i) {
    INFO("particle " << i);
    REQUIRE(std::memcmp(p.pos[i].data(), q.pos[i].data(), 3 * sizeof(double)) == 0);
    REQUIRE(std::memcmp(p.vel[i].data(), q.vel[i].data(), 3 * sizeof(double)) == 0);
    REQUIRE(std::memcmp(p.angvel[i].data(), q.angvel[i].data(), 3 * sizeof(double)) == 0);
    REQUIRE(std::memcmp(p.orient[i].coeffs().data(), q.orient[i].coeffs().data(), 4 * sizeof(double)) == 0);
  }
  REQUIRE(a.scene.pairs.first == b.scene.pairs.first);
  REQUIRE(a.scene.pairs.bonded == b.scene.pairs.bonded);
  const auto& ea = a.scene.energy.channels();
  const auto& eb = b.scene.energy.channels();
  REQUIRE(ea.size() == eb.size());
  for (size_t k = 0; k < ea.size(); ++k) {
    INFO("channel " << ea[k].name);
    REQUIRE(ea[k].name == eb[k].name);
    REQUIRE(std::memcmp(&ea[k].value, &eb[k].value, sizeof(double)) == 0);
  }
}

}  // namespace

TEST_CASE("restore continues bit for bit (adhesive law and linear spring)", "[checkpoint]") {
  for (bool adhesive : {true, false}) {
    INFO((adhesive ? "law.adhesive_friction" : "law.linear_spring"));
    const fs::path dir = scratch(adhesive ? "restore_adhesive" : "restore_spring");
    const std::string file = (dir / "mid.ckpt").string();
    auto ref = collision(adhesive);
    ref->scene.rng.discard(5);
    ref->run({.steps = 600});
    checkpoint::save(*ref, file);
    ref->run({.steps = 900});
    if (adhesive) REQUIRE(ref->scene.pairs.bonded_count() > 0);

    auto resumed = collision(adhesive);
    checkpoint::restore(*resumed, checkpoint::read(file));
    REQUIRE(resumed->scene.step == 600);
    resumed->run({.steps = 900});
    require_identical(*ref, *resumed);
    REQUIRE(ref->scene.rng() == resumed->scene.rng());

    // Restoring into a simulation that was already set up (as a scene that measured its
    // energy before the run) gives the same bits too.
    auto set_up = collision(adhesive);
    set_up->measure_energy();
    checkpoint::restore(*set_up, checkpoint::read(file));
    set_up->run({.steps = 900});
    require_identical(*ref, *set_up);
  }
}

TEST_CASE("restore continues bit for bit while the collider renumbers the particles",
          "[checkpoint][collider]") {
  // The collider renumbers at every list build (sort_every = 1): a resumed run must build its
  // lists and renumber at the same steps, with the same cell order, as the run it continues.
  // Checkpoints at several steps, so that some fall between a build and its renumbering, and
  // one before the first run (no list built yet).
  const std::map<std::string, ParamValue> renumbering{{"sort_every", 1.0}};
  auto ref = collision(true, renumbering);
  ref->run({.steps = 1500});
  for (const int at : {0, 300, 611, 1007}) {
    INFO("checkpoint at step " << at);
    const fs::path dir = scratch("restore_renumbering_" + std::to_string(at));
    const std::string file = (dir / "mid.ckpt").string();
    auto first = collision(true, renumbering);
    if (at > 0) first->run({.steps = uint64_t(at)});
    checkpoint::save(*first, file);
    auto resumed = collision(true, renumbering);
    checkpoint::restore(*resumed, checkpoint::read(file));
    resumed->run({.steps = uint64_t(1500 - at)});
    require_identical(*ref, *resumed);
  }
}

TEST_CASE("the checkpoint records the engines and the run in progress", "[checkpoint]") {
  auto sim = collision(true);
  sim->run({.steps = 3});
  const auto c = checkpoint::capture(*sim);
  REQUIRE(c.engines.size() == 3);
  CHECK(c.engines[1].name == "law.adhesive_friction");
  CHECK(c.pair_states.size() == 1);
  CHECK(c.pair_states[0].key == "law.adhesive_friction");
  CHECK(c.pair_states[0].codec == "bytes");
  CHECK(c.run_start == 0);
  CHECK(c.run_end == 3);
  CHECK_FALSE(c.run_active);
}

TEST_CASE("resume refuses a simulation with different engines", "[checkpoint]") {
  const fs::path dir = scratch("engines");
  auto sim = collision(false);
  sim->run({.steps = 10});
  checkpoint::save(*sim, (dir / "a.ckpt").string());
  const auto c = checkpoint::read((dir / "a.ckpt").string());

  auto& reg = Registry::instance();
  Simulation other;
  other.add(reg.make_engine("collider.linked_cells", {}));
  other.add(reg.make_engine("law.linear_spring", {{"stiffness", 60.0}, {"damping", 1e-9}}));
  other.add(reg.make_engine("integrator.velocity_verlet", {}));
  REQUIRE_THROWS_WITH(checkpoint::restore(other, c),
                      Catch::Contains("a.ckpt") && Catch::Contains("stiffness=50") &&
                          Catch::Contains("stiffness=60"));
  Simulation fewer;
  fewer.add(reg.make_engine("collider.linked_cells", {}));
  REQUIRE_THROWS_WITH(checkpoint::restore(fewer, c), Catch::Contains("3 engines"));
}

TEST_CASE("a parameter added since the checkpoint matches at its default value", "[checkpoint]") {
  const fs::path dir = scratch("added_parameter");
  auto sim = collision(true);
  sim->run({.steps = 10});
  checkpoint::save(*sim, (dir / "a.ckpt").string());
  // As an agglo from before law.adhesive_friction had remember_yield would have written it.
  auto c = checkpoint::read((dir / "a.ckpt").string());
  auto& law = c.engines[1];
  REQUIRE(law.name == "law.adhesive_friction");
  const size_t before = law.params.size();
  std::erase_if(law.params, [](const checkpoint::ParamRecord& p) { return p.name == "remember_yield"; });
  REQUIRE(law.params.size() == before - 1);

  auto resumed = collision(true);
  checkpoint::restore(*resumed, c);
  CHECK(resumed->scene.step == 10);

  auto& reg = Registry::instance();
  Simulation changed;
  changed.add(reg.make_engine("collider.linked_cells", {}));
  changed.add(reg.make_engine("law.adhesive_friction", {{"remember_yield", false}}));
  changed.add(reg.make_engine("integrator.velocity_verlet", {}));
  REQUIRE_THROWS_WITH(checkpoint::restore(changed, c), Catch::Contains("remember_yield=false"));
}

namespace {
struct WithVector {  // not bytewise: saved through its Boost.Serialization serialize()
  std::vector<double> history;
  std::string tag;
  template <class Ar>
  void serialize(Ar& ar, unsigned) {
    ar& history& tag;
  }
};
struct Plain {
  Vec3 a = Vec3::Zero();
  double x = 0;
};
struct Opaque {
  std::vector<int> v;
};
}  // namespace

TEST_CASE("per-pair state codecs: bytewise, Boost.Serialization, unsupported", "[checkpoint][pairs]") {
  STATIC_REQUIRE(pair_state_bytewise<Plain>);
  STATIC_REQUIRE(!std::is_trivially_copyable_v<Plain>);  // Eigen's copy constructor
  STATIC_REQUIRE(!pair_state_bytewise<WithVector>);
  STATIC_REQUIRE(pair_state_serializable<WithVector>);
  STATIC_REQUIRE(!pair_state_serializable<Opaque>);

  PairList pairs;
  pairs.rebuild({{0, 1}, {1, 2}}, 3);
  auto& plain = pairs.state<Plain>("plain");
  plain[1].a = Vec3(1, 2, 3), plain[1].x = 4;
  auto& rich = pairs.state<WithVector>("rich");
  rich[0].history = {1.5, 2.5}, rich[0].tag = "first";
  std::string bytes_plain, bytes_rich;
  pairs.states().at("plain")->save(bytes_plain);
  pairs.states().at("rich")->save(bytes_rich);
  CHECK(std::string(pairs.states().at("plain")->codec()) == "bytes");
  CHECK(std::string(pairs.states().at("rich")->codec()) == "boost");

  PairList copy;
  copy.restore({0, 1}, {1, 2}, {0, 1}, 3);
  copy.state<Plain>("plain");
  copy.state<WithVector>("rich");
  copy.states().at("plain")->load(bytes_plain, 2);
  copy.states().at("rich")->load(bytes_rich, 2);
  CHECK(copy.state<Plain>("plain")[1].a == Vec3(1, 2, 3));
  CHECK(copy.state<Plain>("plain")[1].x == 4);
  CHECK(copy.state<WithVector>("rich")[0].history == std::vector<double>{1.5, 2.5});
  CHECK(copy.state<WithVector>("rich")[0].tag == "first");
  CHECK(copy.incident().size() == 4);

  Simulation sim;
  sim.scene.particles.add_sphere(Vec3::Zero(), 1, 1);
  sim.scene.particles.add_sphere(Vec3(1, 0, 0), 1, 1);
  sim.scene.pairs.rebuild({{0, 1}}, 2);
  sim.scene.pairs.state<Opaque>("law.opaque");
  REQUIRE_THROWS_WITH(checkpoint::capture(sim),
                      Catch::Contains("law.opaque") && Catch::Contains("cannot be saved"));
}

TEST_CASE("corrupt, truncated and incompatible checkpoints are rejected by name", "[checkpoint]") {
  const fs::path dir = scratch("corrupt");
  auto sim = collision(false);
  sim->run({.steps = 20});
  const fs::path good = dir / "good.ckpt";
  checkpoint::save(*sim, good.string());
  REQUIRE_NOTHROW(checkpoint::read(good.string()));
  const std::string bytes = slurp(good);
  REQUIRE(bytes.substr(0, 8) == "AGGLOCKP");
  // No temporary file is left behind.
  for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path() == good);

  auto rejected = [&](const std::string& name, const std::string& content, const std::string& why) {
    const fs::path p = dir / name;
    spit(p, content);
    INFO(name);
    REQUIRE_THROWS_AS(checkpoint::read(p.string()), Error);
    REQUIRE_THROWS_WITH(checkpoint::read(p.string()), Catch::Contains(p.string()) && Catch::Contains(why));
  };
  std::string flipped = bytes;
  flipped[flipped.size() - 100] ^= 0x20;
  rejected("flipped.ckpt", flipped, "checksum mismatch");
  rejected("truncated.ckpt", bytes.substr(0, bytes.size() / 2), "truncated");
  rejected("short.ckpt", bytes.substr(0, 14), "truncated");
  rejected("empty.ckpt", "", "not an agglo checkpoint");
  rejected("text.ckpt", "step,time\n0,0\n", "not an agglo checkpoint");
  std::string newer = bytes;
  newer[8] = 7;
  rejected("newer.ckpt", newer, "incompatible checkpoint format version 7");
  std::string extra = bytes + "junk";
  rejected("extra.ckpt", extra, "bytes after the payload");
  const auto hpos = bytes.find("boost_archive=");
  REQUIRE(hpos != std::string::npos);
  std::string other_boost = bytes;
  other_boost[hpos + 14] = 'X';
  rejected("boost.ckpt", other_boost, "Boost archive version");
  REQUIRE_THROWS_WITH(checkpoint::read((dir / "missing.ckpt").string()),
                      Catch::Contains("missing.ckpt") && Catch::Contains("cannot open"));
}

// ---- The agglo program ----------------------------------------------------------------------

namespace {
const std::string kScene = std::string(AGGLO_SOURCE_DIR) + "/tests/checkpoint/scenes/springs.lua";

int run_agglo(const fs::path& dir, const std::string& args, std::string* output = nullptr) {
  const std::string log = (dir / "log.txt").string();
  const std::string cmd =
      "cd '" + dir.string() + "' && '" AGGLO_BINARY "' " + args + " > '" + log + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  if (output) *output = slurp(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
}  // namespace

TEST_CASE("agglo resume after sim:save and after a second run is bit-identical", "[checkpoint][program]") {
  const fs::path dir = scratch("program");
  std::string out;
  REQUIRE(run_agglo(dir, "run '" + kScene + "' out=full.txt", &out) == 0);
  const std::string full = slurp(dir / "full.txt");
  REQUIRE(full.rfind("step 3000 ", 0) == 0);

  // sim:save between two runs; resume skips the first run and restores at the save.
  REQUIRE(run_agglo(dir, "run '" + kScene + "' save_at=1000 ckpt=saved.ckpt out=a.txt", &out) == 0);
  REQUIRE(slurp(dir / "a.txt") == full);
  REQUIRE(run_agglo(dir, "resume saved.ckpt out=b.txt", &out) == 0);
  INFO(out);
  CHECK(out.find("skipping run 1") != std::string::npos);
  REQUIRE(slurp(dir / "b.txt") == full);

  // recorder.checkpoint inside the second of two runs.
  REQUIRE(run_agglo(dir, "run '" + kScene + "' first=500 every=800 ckpt=rec.ckpt out=c.txt", &out) == 0);
  REQUIRE(slurp(dir / "c.txt") == full);
  const auto c = checkpoint::read((dir / "rec.ckpt").string());
  CHECK(c.step == 2400);  // the last multiple of 800 steps
  CHECK(c.info.at("point") == "run");
  CHECK(c.info.at("ordinal") == "2");
  CHECK(c.run_end == 3000);
  REQUIRE(run_agglo(dir, "resume rec.ckpt out=d.txt", &out) == 0);
  REQUIRE(slurp(dir / "d.txt") == full);

  // A corrupt checkpoint: a clear message naming the file, exit status 1.
  std::string bytes = slurp(dir / "rec.ckpt");
  bytes[bytes.size() / 2] ^= 1;
  spit(dir / "bad.ckpt", bytes);
  REQUIRE(run_agglo(dir, "resume bad.ckpt", &out) == 1);
  CHECK(out.find("bad.ckpt: corrupt checkpoint: checksum mismatch") != std::string::npos);
}

TEST_CASE("kill -TERM of a running agglo run writes a checkpoint and resume is bit-identical",
          "[checkpoint][program][signal]") {
  const fs::path dir = scratch("sigterm");
  REQUIRE(run_agglo(dir, "run '" + kScene + "' out=full.txt") == 0);
  const std::string full = slurp(dir / "full.txt");

  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    if (chdir(dir.c_str()) != 0) _exit(99);
    if (std::FILE* log = std::fopen("run.log", "w")) dup2(fileno(log), 2);
    execl(AGGLO_BINARY, AGGLO_BINARY, "run", kScene.c_str(), "slow=0.001", "mark=200",
          "ckpt=term.ckpt", "out=killed.txt", (char*)nullptr);
    _exit(98);
  }
  // Wait for the marker the scene writes at step 200, then send SIGTERM.
  for (int k = 0; k < 600 && !fs::exists(dir / "springs.marker"); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  REQUIRE(fs::exists(dir / "springs.marker"));
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 1);
  const std::string log = slurp(dir / "run.log");
  INFO(log);
  CHECK(log.find("stopped by SIGTERM at step") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "killed.txt"));
  const auto c = checkpoint::read((dir / "term.ckpt").string());
  CHECK(c.step >= 200);
  CHECK(c.step < 3000);
  CHECK(c.run_active);

  std::string out;
  REQUIRE(run_agglo(dir, "resume term.ckpt slow=0 out=resumed.txt", &out) == 0);
  INFO(out);
  REQUIRE(slurp(dir / "resumed.txt") == full);
}

namespace {
// summary.json without its wall-clock fields.
std::string summary_without_wall_time(const fs::path& p) {
  std::istringstream in(slurp(p));
  std::string out;
  for (std::string line; std::getline(in, line);)
    if (line.find("wall_seconds") == std::string::npos &&
        line.find("particle_steps_per_second") == std::string::npos)
      out += line + "\n";
  return out;
}
}  // namespace

TEST_CASE("an aggregate collision killed with SIGTERM midway resumes to the same summary",
          "[checkpoint][program][signal][collision]") {
  const std::string scene = std::string(AGGLO_SOURCE_DIR) + "/scenes/aggregate_collision.lua";
  if (!fs::exists(scene)) {
    WARN("scenes/aggregate_collision.lua not found");
    return;
  }
  const fs::path dir = scratch("collision");
  const std::string opts = " n=16 t_end=6e-7 snapshots=0 picture=false progress=false";
  const auto t0 = std::chrono::steady_clock::now();
  std::string out;
  REQUIRE(run_agglo(dir, "run '" + scene + "'" + opts + " out=full", &out) == 0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string full = summary_without_wall_time(dir / "full/summary.json");
  REQUIRE(full.find("\"f_gro\"") != std::string::npos);

  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    if (chdir(dir.c_str()) != 0) _exit(99);
    if (std::FILE* log = std::fopen("run.log", "w")) dup2(fileno(log), 2), dup2(fileno(log), 1);
    const std::string a = "n=16", b = "t_end=6e-7";
    execl(AGGLO_BINARY, AGGLO_BINARY, "run", scene.c_str(), a.c_str(), b.c_str(), "snapshots=0",
          "picture=false", "progress=false", "out=killed", (char*)nullptr);
    _exit(98);
  }
  // Kill midway: energy.csv first appears after 100 of its ~400 rows, a quarter of the run in
  // (waiting for a fixed time would depend on the machine's load).
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(20 * wall + 30);
  while (!fs::exists(dir / "killed/energy.csv") && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  const std::string log = slurp(dir / "run.log");
  INFO(log);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 1);
  REQUIRE(log.find("stopped by SIGTERM") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "killed/summary.json"));
  const auto c = checkpoint::read((dir / checkpoint::kDefaultFile).string());
  CHECK(c.step > 0);
  CHECK(c.step < c.run_end);
  CHECK(c.engines.at(1).name == "law.adhesive_friction");

  REQUIRE(run_agglo(dir, std::string("resume ") + checkpoint::kDefaultFile, &out) == 0);
  INFO(out);
  REQUIRE(summary_without_wall_time(dir / "killed/summary.json") == full);
  // The checkpoint holds the recorders' state of the last step, not their final flush at the
  // signal, so the resumed energy.csv has no extra row there: the same file, byte for byte.
  CHECK(slurp(dir / "killed/energy.csv") == slurp(dir / "full/energy.csv"));
}
