cmake_minimum_required(VERSION 3.20)
project(agglo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
option(AGGLO_NATIVE "Optimise for this machine's CPU (-march=native)" ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
if(AGGLO_NATIVE)
  add_compile_options($<$<CONFIG:Release>:-march=native>)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
# Nothing reads errno after a math call; without it sqrt is one instruction and vectorises.
add_compile_options(-fno-math-errno)
# GCC 12 reports false positives inside std::variant and std::string copies (GCC PR 105562, 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-maybe-uninitialized -Wno-restrict)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Lua 5.4 REQUIRED)
find_package(OpenMP REQUIRED)
find_package(Python3 COMPONENTS Interpreter Development)
find_package(Boost 1.74 REQUIRED COMPONENTS serialization)
find_package(Catch2 REQUIRED)

# core/: the engine loop, storage, registry. Knows no physics and no scripting language.
file(GLOB AGGLO_CORE_SOURCES CONFIGURE_DEPENDS core/*.cpp)
add_library(agglo_core STATIC ${AGGLO_CORE_SOURCES})
target_include_directories(agglo_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(agglo_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX Boost::serialization)
target_compile_definitions(agglo_core PUBLIC AGGLO_VERSION="${PROJECT_VERSION}")

# plugins/: every .cpp registers itself; an OBJECT library keeps the static registrars alive.
file(GLOB_RECURSE AGGLO_PLUGIN_SOURCES CONFIGURE_DEPENDS plugins/*.cpp)
add_library(agglo_plugins OBJECT ${AGGLO_PLUGIN_SOURCES})
target_link_libraries(agglo_plugins PUBLIC agglo_core)

# scripting/lua/: the embedded interpreter and its generic, spec-driven bindings; OBJECT so
# that subcommands registering themselves (sweep, resume) are never dropped by the linker.
file(GLOB AGGLO_LUA_SOURCES CONFIGURE_DEPENDS scripting/lua/*.cpp)
list(FILTER AGGLO_LUA_SOURCES EXCLUDE REGEX "main\\.cpp$")
add_library(agglo_lua OBJECT ${AGGLO_LUA_SOURCES})
target_include_directories(agglo_lua PUBLIC ${LUA_INCLUDE_DIR})
target_link_libraries(agglo_lua PUBLIC agglo_core ${LUA_LIBRARIES})

add_executable(agglo scripting/lua/main.cpp)
target_link_libraries(agglo PRIVATE agglo_plugins agglo_lua)

enable_testing()
add_subdirectory(tests)
if(EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(EXISTS ${CMAKE_SOURCE_DIR}/scripting/python/CMakeLists.txt AND Python3_FOUND)
  add_subdirectory(scripting/python)
endif()
