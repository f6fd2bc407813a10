#pragma once
// The sweep file of `agglo sweep` (Lua, returns a table): its fields, and its cases - the
// Cartesian product of `params` plus `fixed` - each with a stable id. See docs/sweeps.md.
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "scripting/lua/sweep_json.hpp"

namespace agglo::lua::sweep {

struct Case {
  std::string id;   // 12 hex digits of a 64-bit FNV-1a hash of `key`
  std::string key;  // canonical: name=value pairs sorted by name, space separated
  std::vector<std::pair<std::string, Json>> values;  // every override, sorted by name
  std::vector<std::string> args() const;            // "name=value" for `agglo run`
};

// The text a value gets on the `agglo run` command line (shortest round-trip for numbers).
std::string arg_text(const Json& v);
Case make_case(std::vector<std::pair<std::string, Json>> values);

struct SlurmOptions {
  int cpus_per_task = 1;
  int max_parallel = 0;  // %N on the array; 0: no limit
  int max_array = 1000;  // Slurm's default MaxArraySize is 1001
  std::string time, partition, mem, account;
  std::vector<std::string> extra;  // further "#SBATCH ..." arguments
};

struct Spec {
  // scene and out: absolute paths; overrides: " k=v ..." from the command line
  std::string file, name, scene, out, overrides;
  std::vector<std::pair<std::string, std::vector<Json>>> params;  // sorted by name
  std::vector<std::pair<std::string, Json>> fixed;
  double timeout = 0;  // seconds per case, 0: none
  int workers = 0, threads = 0;
  SlurmOptions slurm;
  std::vector<Case> cases;
};

// A command-line value: true/false, a number (text kept), else a string.
Json parse_override(const std::string& text);
// Runs the sweep file with `arg` set from the command line's key=value pairs.
Spec read_spec(const std::string& file, const std::map<std::string, std::string>& overrides);

}  // namespace agglo::lua::sweep
