#include "core/particles.hpp"

#include <cmath>

#include "core/parallel.hpp"

namespace agglo {

void Particles::reserve(size_t n) {
  for (auto* v : {&pos, &vel, &angvel, &force, &torque}) v->reserve(n);
  orient.reserve(n);
  for (auto* v : {&radius, &mass, &inertia}) v->reserve(n);
  material.reserve(n);
  group.reserve(n);
}

size_t Particles::add(const Vec3& x, double r, double m, double moment, int32_t group_id,
                      int32_t material_id) {
  pos.push_back(x);
  for (auto* v : {&vel, &angvel, &force, &torque}) v->push_back(Vec3::Zero());
  orient.push_back(Quat::Identity());
  radius.push_back(r);
  mass.push_back(m);
  inertia.push_back(moment);
  group.push_back(group_id);
  material.push_back(material_id);
  return size() - 1;
}

size_t Particles::add_sphere(const Vec3& x, double r, double density, int32_t group_id,
                             int32_t material_id) {
  const double m = 4.0 / 3.0 * M_PI * density * r * r * r;
  return add(x, r, m, 0.4 * m * r * r, group_id, material_id);
}

void Particles::append(const Particles& o) {
  auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
  cat(pos, o.pos), cat(vel, o.vel), cat(angvel, o.angvel), cat(force, o.force);
  cat(torque, o.torque), cat(orient, o.orient), cat(radius, o.radius), cat(mass, o.mass);
  cat(inertia, o.inertia), cat(material, o.material), cat(group, o.group);
}

namespace {
// v in the new order, gathered into `buf`, which then holds v's old array (the next field of
// the same type reuses it). In parallel for large scenes (a pure copy).
template <class T>
void apply(BigVector<T>& v, const std::vector<uint32_t>& order, BigVector<T>& buf,
           const std::vector<long>* cuts) {
  const long n = long(order.size());
  buf.resize(size_t(n));
  parallel_for(n, 4096, [&](long k) { buf[size_t(k)] = v[order[size_t(k)]]; }, cuts);
  v.swap(buf);
}
}  // namespace

void Particles::permute(const std::vector<uint32_t>& order) {
  PermuteScratch scratch;
  permute(order, scratch);
}

void Particles::permute(const std::vector<uint32_t>& order, PermuteScratch& s, const std::vector<long>* cuts) {
  for (auto* v : {&pos, &vel, &angvel, &force, &torque}) apply(*v, order, s.vec3, cuts);
  if (prev_force.size() == order.size()) apply(prev_force, order, s.vec3, cuts);
  apply(orient, order, s.quat, cuts);
  for (auto* v : {&radius, &mass, &inertia}) apply(*v, order, s.real, cuts);
  for (auto* v : {&material, &group}) apply(*v, order, s.int32, cuts);
}

void Particles::clear() { *this = Particles{}; }

double Particles::total_mass() const {
  double m = 0;
  for (double x : mass) m += x;
  return m;
}

}  // namespace agglo
