#pragma once
// Particle storage as structure-of-arrays: one contiguous array per field (on huge pages when
// large: core/big_vector.hpp), so that loops over one quantity stream through memory. Spheres
// only; orientation is kept so that laws can fix vectors in the bodies (e.g. contact pointers).
#include <cstdint>
#include <vector>

#include "core/big_vector.hpp"
#include "core/vec.hpp"

namespace agglo {

struct Particles {
  BigVector<Vec3> pos, vel, angvel, force, torque;
  // The forces of the previous evaluation, kept (by swapping arrays, not copying) only while
  // an engine asks for them: Simulation::keep_previous_forces. Zero before the first step.
  BigVector<Vec3> prev_force;
  BigVector<Quat> orient;
  BigVector<double> radius, mass, inertia;
  BigVector<int32_t> material, group;

  size_t size() const { return pos.size(); }
  void reserve(size_t n);
  // Appends one particle at rest with identity orientation; returns its index.
  size_t add(const Vec3& x, double r, double m, double moment, int32_t group_id = 0,
             int32_t material_id = 0);
  // Appends a homogeneous solid sphere of the given density.
  size_t add_sphere(const Vec3& x, double r, double density, int32_t group_id = 0,
                    int32_t material_id = 0);
  void append(const Particles& other);
  // Buffers for permute(), kept by a caller that renumbers often, so that a renumbering
  // reuses memory instead of touching fresh pages (one array per element type).
  struct PermuteScratch {
    BigVector<Vec3> vec3;
    BigVector<Quat> quat;
    BigVector<double> real;
    BigVector<int32_t> int32;
  };
  // Reorders every field: new index k holds old particle order[k].
  void permute(const std::vector<uint32_t>& order);
  // (With `cuts`, parallel_pieces' cuts of the new indices: each thread gathers its piece.)
  void permute(const std::vector<uint32_t>& order, PermuteScratch& scratch,
               const std::vector<long>* cuts = nullptr);
  // Removes every particle.
  void clear();
  double total_mass() const;
};

}  // namespace agglo
