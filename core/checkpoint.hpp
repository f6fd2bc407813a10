#pragma once
// Checkpoints: the whole simulation in one file, written atomically, read back bit for bit.
//
// A checkpoint holds the scene (particles with forces and orientations, the pair table with
// its bonded flags and every per-pair state array by key, the energy ledger, time, step, dt
// and the random-number state), the engine list (registry names, parameters, each engine's
// internal state from Engine::save_state; callbacks cannot be saved, only that they were
// given), the run in progress (start and end step) and Simulation::info (the Lua layer's
// scene path, overrides and point in the script). See docs/checkpoint.md.
//
// File layout: "AGGLOCKP", format version (u32), header length (u32), header text
// ("key=value" lines: agglo version, Boost archive version, compiler, ...), payload length
// (u64), FNV-1a 64 checksum of the payload (u64), payload (a Boost binary archive). Reading
// checks each of these and throws agglo::Error naming the file and the problem.
#include <csignal>
#include <cstdint>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <boost/archive/binary_iarchive.hpp>
#include <boost/archive/binary_oarchive.hpp>
#include <boost/serialization/vector.hpp>

#include "core/simulation.hpp"

namespace agglo {

// Boost.Serialization of per-pair state arrays whose type has serialize() (core/pairs.hpp).
namespace detail {
template <class T>
void save_pair_states(const BigVector<T>& v, std::string& out) {
  std::ostringstream s(std::ios::binary);
  {
    boost::archive::binary_oarchive ar(s, boost::archive::no_header);
    ar << v;
  }
  out = s.str();
}
template <class T>
void load_pair_states(BigVector<T>& v, const std::string& in) {
  std::istringstream s(in, std::ios::binary);
  boost::archive::binary_iarchive ar(s, boost::archive::no_header);
  ar >> v;
}
}  // namespace detail

namespace checkpoint {

constexpr uint32_t kFormatVersion = 1;
constexpr const char* kDefaultFile = "agglo.checkpoint";

struct ParamRecord {
  std::string name;
  int kind = 0;       // ParamKind
  double number = 0;  // Real, Integer, Bool (0/1), Particles (count)
  std::string text;   // String; "given" for a Callback
};

struct EngineRecord {
  std::string name;
  int kind = 0;  // EngineKind
  std::vector<ParamRecord> params;
  std::string state;  // Engine::save_state()
};

struct PairStateRecord {
  std::string key, type, codec;
  uint64_t element_size = 0, count = 0;
  std::string bytes;
};

struct ChannelRecord {
  std::string name;
  int kind = 0;  // EnergyKind
  double value = 0;
};

struct Checkpoint {
  std::string file;                            // where it was read from (not stored)
  std::map<std::string, std::string> header;   // of the file read (not stored in the payload)
  std::map<std::string, std::string> info;     // Simulation::info
  double time = 0, dt = 0;
  uint64_t step = 0;
  std::string rng;  // std::mt19937_64 in its text form
  bool allow_unstable_dt = false;
  // Particles, vectors flattened (x, y, z per particle; quaternions as w, x, y, z).
  std::vector<double> pos, vel, angvel, force, torque, orient, radius, mass, inertia;
  std::vector<int32_t> material, group;
  std::vector<uint32_t> first, second;
  std::vector<uint8_t> bonded;
  std::vector<PairStateRecord> pair_states;
  std::vector<ChannelRecord> energy;
  std::vector<EngineRecord> engines;
  bool run_active = false;
  uint64_t run_start = 0, run_end = 0;

  size_t particle_count() const { return radius.size(); }
};

// The simulation's state now (the run in progress is taken from sim.current_run()).
Checkpoint capture(const Simulation& sim);
// Writes atomically (temporary file, then rename); throws agglo::Error on failure.
void write(const Checkpoint& c, const std::string& path);
// capture + write; a simulation not set up yet is set up first (initial forces evaluated).
void save(Simulation& sim, const std::string& path);
// Reads and validates; throws agglo::Error "<path>: <problem>" for a missing, truncated,
// corrupt or incompatible file.
Checkpoint read(const std::string& path);

// Restores the saved state into `sim`, a freshly composed simulation with the same engines
// (same names in the same order and, for all but recorders, the same parameters; otherwise
// agglo::Error names the first difference). Runs setup() if needed, evaluates colliders and
// laws once at the restored instant so their caches are warm, puts the saved scene back over
// whatever that evaluation changed, then calls each engine's load_state(). Afterwards stepping
// `sim` gives the same bits as stepping the simulation that was saved.
void restore(Simulation& sim, const Checkpoint& c);

// The file a checkpoint of `sim` goes to when no path is given: recorder.checkpoint's `file`
// if the simulation has one, else kDefaultFile.
std::string default_path(const Simulation& sim);

// A one-line description: "step N, t = T s, P particles, C contacts".
std::string describe(const Checkpoint& c);

// While alive, SIGTERM and SIGINT request a stop of `sim` (after the current step) instead of
// killing the process; a second signal kills as usual. The previous handlers are restored on
// destruction. signal() tells which signal arrived (0: none).
class SignalGuard {
 public:
  explicit SignalGuard(Simulation& sim);
  ~SignalGuard();
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;
  int signal() const;

 private:
  struct sigaction old_term_ {}, old_int_ {};
  Simulation* previous_ = nullptr;
  int previous_signal_ = 0;
};
const char* signal_name(int sig);

}  // namespace checkpoint
}  // namespace agglo
