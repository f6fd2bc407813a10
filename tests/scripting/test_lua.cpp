// The Lua layer in-process (agglo::lua::Interpreter, run_file): overrides, error locations,
// callbacks, plugin errors.
#include <catch2/catch.hpp>

#include <string>

#include "core/error.hpp"
#include "scripting/lua/bindings.hpp"
#include "scripting/lua/lua_api.hpp"

using Catch::Matchers::Contains;
using agglo::lua::Interpreter;

namespace {

std::string fixture(const std::string& name) {
  return std::string(AGGLO_SOURCE_DIR) + "/tests/scripting/fixtures/" + name;
}

// The agglo::Error message of running the fixture (fails the test if it runs cleanly).
std::string error_of(const std::string& name) {
  Interpreter lua;
  try {
    agglo::lua::run_file(lua.state(), fixture(name));
  } catch (const agglo::Error& e) {
    return e.what();
  }
  FAIL(name << " ran without error");
  return "";
}

double global_number(lua_State* L, const char* name) {
  lua_getglobal(L, name);
  REQUIRE(lua_type(L, -1) == LUA_TNUMBER);
  const double x = lua_tonumber(L, -1);
  lua_pop(L, 1);
  return x;
}

}  // namespace

TEST_CASE("overrides reach the script with numbers and booleans parsed", "[lua]") {
  Interpreter lua({{"n", "2000"}, {"x", "0.8e-9"}, {"neg", "-3"}, {"flag", "true"},
                   {"off", "false"}, {"name", "hello"}, {"typo", "1"}});
  lua_State* L = lua.state();
  agglo::lua::run_file(L, fixture("overrides.lua"));
  CHECK(global_number(L, "n_val") == 2000);
  CHECK(global_number(L, "x_val") == 0.8e-9);
  lua_getglobal(L, "flag_val");
  CHECK(lua_type(L, -1) == LUA_TBOOLEAN);
  CHECK(lua_toboolean(L, -1) == 1);
  lua_getglobal(L, "name_val");
  REQUIRE(lua_type(L, -1) == LUA_TSTRING);
  CHECK(std::string(lua_tostring(L, -1)) == "hello");
  lua_pop(L, 2);
  // Only the override the script never read is reported (reading an absent key is fine).
  CHECK(agglo::lua::unused_overrides(L) == std::vector<std::string>{"typo"});
}

TEST_CASE("without overrides arg.key is nil and nothing is unused", "[lua]") {
  Interpreter lua;
  agglo::lua::run_file(lua.state(), fixture("overrides.lua"));
  lua_getglobal(lua.state(), "n_val");
  CHECK(lua_isnil(lua.state(), -1));
  lua_pop(lua.state(), 1);
  CHECK(agglo::lua::unused_overrides(lua.state()).empty());
}

TEST_CASE("a syntax error reports file and line", "[lua]") {
  const std::string msg = error_of("syntax_error.lua");
  CHECK_THAT(msg, Contains("syntax_error.lua:3:"));
}

TEST_CASE("a runtime error reports file and line", "[lua]") {
  const std::string msg = error_of("runtime_error.lua");
  CHECK_THAT(msg, Contains("runtime_error.lua:3:"));
  CHECK_THAT(msg, Contains("settings"));
}

TEST_CASE("a missing scene file is an error naming it", "[lua]") {
  CHECK_THAT(error_of("no_such_scene.lua"), Contains("no_such_scene.lua"));
}

TEST_CASE("an error inside a recorder.callback reports the callback's file and line", "[lua]") {
  Interpreter lua;
  std::string msg;
  try {
    agglo::lua::run_file(lua.state(), fixture("callback_error.lua"));
  } catch (const agglo::Error& e) {
    msg = e.what();
  }
  INFO(msg);
  CHECK_THAT(msg, Contains("callback_error.lua:9:"));   // where the callback failed
  CHECK_THAT(msg, Contains("diagnostic failed at step 10"));
  CHECK_THAT(msg, Contains("callback_error.lua:11:"));  // the sim:run that ran it
  // The callback ran at steps 5 and 10 (every = 5).
  CHECK(global_number(lua.state(), "calls") == 2);
}

TEST_CASE("callbacks read the scene and can stop the run", "[lua]") {
  Interpreter lua;
  lua_State* L = lua.state();
  agglo::lua::run_file(L, fixture("scene_access.lua"));
  CHECK(global_number(L, "done") == 50);
  CHECK(global_number(L, "final_step") == 50);
  lua_getglobal(L, "seen");
  REQUIRE(lua_istable(L, -1));
  REQUIRE(luaL_len(L, -1) == 6);  // at start (step 0), then steps 10, 20, .., 50
  for (int k = 1; k <= 6; ++k) {
    lua_geti(L, -1, k);
    lua_getfield(L, -1, "step");
    CHECK(lua_tonumber(L, -1) == 10 * (k - 1));
    lua_getfield(L, -2, "time");
    CHECK(lua_tonumber(L, -1) == Approx(1e-12 * 10 * (k - 1)).epsilon(1e-9));
    lua_getfield(L, -3, "n");
    CHECK(lua_tonumber(L, -1) == 2);
    lua_getfield(L, -4, "x");
    CHECK(lua_tonumber(L, -1) == Approx(2.0 * 1e-12 * 10 * (k - 1)).margin(1e-20));
    lua_pop(L, 5);
  }
  lua_pop(L, 1);
}

TEST_CASE("timing accounts each engine's wall time while it is on; sim.pairs counts listed pairs",
          "[lua]") {
  Interpreter lua;
  lua_State* L = lua.state();
  agglo::lua::run_file(L, fixture("timing.lua"));
  CHECK(global_number(L, "pairs") == 1);
  const char* expected[] = {"collider.linked_cells", "law.linear_spring",
                            "integrator.velocity_verlet", "particle_pass"};
  lua_getglobal(L, "names");
  lua_getglobal(L, "seconds");
  REQUIRE(luaL_len(L, -2) == 4);
  double sum = 0;
  for (int k = 1; k <= 4; ++k) {
    lua_geti(L, -2, k);
    CHECK(std::string(lua_tostring(L, -1)) == expected[k - 1]);
    lua_geti(L, -2, k);
    const double t = lua_tonumber(L, -1);
    CHECK(t >= 0);
    sum += t;
    lua_pop(L, 2);
  }
  lua_pop(L, 2);
  CHECK(sum > 0);
  CHECK(sum <= global_number(L, "wall"));  // parts of the timed run, measured inside it
  lua_getglobal(L, "unchanged");
  CHECK(lua_toboolean(L, -1));  // nothing is added once timing is off
  lua_pop(L, 1);
}

TEST_CASE("an out-of-range parameter names its range and unit and the script line", "[lua]") {
  const std::string msg = error_of("out_of_range.lua");
  CHECK_THAT(msg, Contains("out_of_range.lua:4:"));
  CHECK_THAT(msg, Contains("law.linear_spring.stiffness"));
  CHECK_THAT(msg, Contains("[1e-12, 1e+12] N/m"));
}

TEST_CASE("an unknown parameter lists the valid ones with the script line", "[lua]") {
  const std::string msg = error_of("unknown_parameter.lua");
  CHECK_THAT(msg, Contains("unknown_parameter.lua:3:"));
  CHECK_THAT(msg, Contains("'stifness'"));
  CHECK_THAT(msg, Contains("stiffness, damping"));
}

TEST_CASE("an unknown plugin name lists the known ones", "[lua]") {
  const std::string msg = error_of("unknown_plugin.lua");
  CHECK_THAT(msg, Contains("unknown_plugin.lua:4:"));
  CHECK_THAT(msg, Contains("law.linear_sprong"));
  CHECK_THAT(msg, Contains("law.linear_spring"));
  CHECK_THAT(msg, Contains("collider.linked_cells"));
}
