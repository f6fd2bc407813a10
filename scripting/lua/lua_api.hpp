#pragma once
// Small helpers over the Lua 5.4 C API. Lua is C and reports errors by longjmp, which would
// skip C++ destructors; so every C function agglo exposes runs inside guarded(), reads its
// arguments with the throwing checkers below (never luaL_check*), and turns C++ exceptions
// into Lua errors only after its C++ locals are gone.
#include <string>

extern "C" {
#include <lauxlib.h>
#include <lua.h>
#include <lualib.h>
}

#include "core/error.hpp"
#include "core/vec.hpp"

namespace agglo::lua {

// Calls F; a thrown exception becomes a Lua error "file:line: message" at the caller.
template <int (*F)(lua_State*)>
int guarded(lua_State* L) {
  {
    std::string message;
    try {
      return F(L);
    } catch (const std::exception& e) {
      message = e.what();
    }
    luaL_where(L, 1);
    lua_pushlstring(L, message.data(), message.size());
  }  // (Lua now holds a copy: the message is freed before lua_error's longjmp)
  lua_concat(L, 2);
  return lua_error(L);
}

double check_number(lua_State* L, int idx, const char* what);
long check_index(lua_State* L, int idx, long n, const char* what);  // 1-based in, 0-based out
std::string check_string(lua_State* L, int idx, const char* what);
Vec3 check_vec3(lua_State* L, int idx, const char* what);  // {x, y, z}
void push_vec3(lua_State* L, const Vec3& v);               // three return values

// Runs the function on the stack top with `nargs` arguments under a traceback handler;
// throws agglo::Error carrying Lua's "file:line: message" if it fails.
void protected_call(lua_State* L, int nargs, int nresults);

}  // namespace agglo::lua
