// recorder.vtk: particle snapshots as VTK XML PolyData (.vtp), one vertex per particle, with
// point data radius, velocity, angular_velocity, group, fragment (0 = largest, see
// plugins/analysis/fragments.hpp) and coordination (bonded contacts), plus a ParaView
// collection file <prefix>.pvd listing every snapshot with its simulated time. Every file is
// written atomically, so ParaView never sees a half-written snapshot or collection.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"
#include "plugins/analysis/fragments.hpp"

namespace agglo {
namespace {

std::string base64(const std::vector<unsigned char>& in) {
  static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint32_t(in[i]) << 16) | (uint32_t(in[i + 1]) << 8) | in[i + 2];
    out += tbl[(v >> 18) & 63], out += tbl[(v >> 12) & 63], out += tbl[(v >> 6) & 63],
        out += tbl[v & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint32_t(in[i]) << 16;
    out += tbl[(v >> 18) & 63], out += tbl[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint32_t(in[i]) << 16) | (uint32_t(in[i + 1]) << 8);
    out += tbl[(v >> 18) & 63], out += tbl[(v >> 12) & 63], out += tbl[(v >> 6) & 63], out += '=';
  }
  return out;
}

std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

class VtkRecorder final : public Engine {
 public:
  explicit VtkRecorder(const Params& p)
      : every_(uint64_t(p.integer("every"))), dir_(p.text("dir")), prefix_(p.text("prefix")),
        binary_(p.text("format") == "binary") {}
  EngineKind kind() const override { return EngineKind::Recorder; }

  void setup(Simulation&) override { make_directories(dir_); }
  void start(Simulation& sim) override { snapshot(sim); }
  bool observes(uint64_t step) const override { return step % every_ == 0; }
  void step(Simulation& sim) override {
    if (sim.scene.step % every_ == 0) snapshot(sim);
  }
  void finish(Simulation& sim) override {
    if (!written_ || last_step_ != sim.scene.step) snapshot(sim);
  }

  // The snapshots listed so far, so that a resumed run extends the same .pvd.
  std::string save_state() const override {
    std::string out;
    for (const auto& e : entries_) out += e;
    return out;
  }
  void load_state(const std::string& bytes) override {
    entries_.clear();
    std::istringstream in(bytes);
    for (std::string line; std::getline(in, line);) entries_.push_back(line + "\n");
  }

 private:
  // One DataArray of n tuples of `comp` components, from a function giving component c of i.
  template <class T, class F>
  void array(std::ostream& o, const char* type, const char* name, size_t n, int comp, F&& get) {
    o << "        <DataArray type=\"" << type << "\"";
    if (name) o << " Name=\"" << name << "\"";
    if (comp > 1) o << " NumberOfComponents=\"" << comp << "\"";
    o << " format=\"" << (binary_ ? "binary" : "ascii") << "\">\n";
    if (binary_) {
      const uint64_t bytes = uint64_t(n) * uint64_t(comp) * sizeof(T);
      std::vector<unsigned char> buf(sizeof(uint64_t) + bytes);
      std::memcpy(buf.data(), &bytes, sizeof bytes);
      unsigned char* w = buf.data() + sizeof bytes;
      for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < comp; ++c) {
          const T v = T(get(i, c));
          std::memcpy(w, &v, sizeof v);
          w += sizeof v;
        }
      o << base64(buf) << "\n";
    } else {
      for (size_t i = 0; i < n; ++i) {
        for (int c = 0; c < comp; ++c) {
          if constexpr (std::is_floating_point_v<T>)
            o << num(double(get(i, c)));
          else
            o << int64_t(get(i, c));
          o << (c + 1 < comp ? ' ' : '\n');
        }
      }
    }
    o << "        </DataArray>\n";
  }

  void snapshot(Simulation& sim) {
    const auto& sc = sim.scene;
    const auto& p = sc.particles;
    const size_t n = p.size();
    const std::vector<uint32_t> frag = fragment_ids(sc.pairs, n);
    const std::vector<uint32_t> coord = bonded_coordination(sc.pairs, n);
    char name[64];
    std::snprintf(name, sizeof name, "_%010llu.vtp", (unsigned long long)sc.step);
    const std::string file = prefix_ + name;
    {
      AtomicFile f(dir_ + "/" + file);
      auto& o = f.stream();
      o << "<?xml version=\"1.0\"?>\n"
           "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
           "header_type=\"UInt64\">\n  <PolyData>\n"
           "    <FieldData>\n"
           "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" "
           "format=\"ascii\">"
        << num(sc.time) << "</DataArray>\n    </FieldData>\n"
        << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
        << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        << "      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n";
      array<double>(o, "Float64", "radius", n, 1, [&](size_t i, int) { return p.radius[i]; });
      array<double>(o, "Float64", "velocity", n, 3, [&](size_t i, int c) { return p.vel[i][c]; });
      array<double>(o, "Float64", "angular_velocity", n, 3,
                    [&](size_t i, int c) { return p.angvel[i][c]; });
      array<int32_t>(o, "Int32", "group", n, 1, [&](size_t i, int) { return p.group[i]; });
      array<int32_t>(o, "Int32", "fragment", n, 1, [&](size_t i, int) { return frag[i]; });
      array<int32_t>(o, "Int32", "coordination", n, 1, [&](size_t i, int) { return coord[i]; });
      o << "      </PointData>\n      <Points>\n";
      array<double>(o, "Float64", nullptr, n, 3, [&](size_t i, int c) { return p.pos[i][c]; });
      o << "      </Points>\n      <Verts>\n";
      array<int64_t>(o, "Int64", "connectivity", n, 1, [](size_t i, int) { return i; });
      array<int64_t>(o, "Int64", "offsets", n, 1, [](size_t i, int) { return i + 1; });
      o << "      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
      f.commit();
    }
    entries_.push_back("    <DataSet timestep=\"" + num(sc.time) + "\" group=\"\" part=\"0\" file=\"" +
                       file + "\"/>\n");
    std::string pvd =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
        "byte_order=\"LittleEndian\">\n  <Collection>\n";
    for (const auto& e : entries_) pvd += e;
    pvd += "  </Collection>\n</VTKFile>\n";
    write_file_atomic(dir_ + "/" + prefix_ + ".pvd", pvd);
    written_ = true;
    last_step_ = sc.step;
  }

  uint64_t every_;
  std::string dir_, prefix_;
  bool binary_;
  std::vector<std::string> entries_;
  bool written_ = false;
  uint64_t last_step_ = 0;
};

const Registrar reg{EnginePlugin{
    "recorder.vtk", EngineKind::Recorder,
    "Particle snapshots for ParaView: <dir>/<prefix>_<step>.vtp (VTK XML PolyData, one vertex "
    "per particle; point data radius [m], velocity [m/s], angular_velocity [rad/s], group, "
    "fragment (0 = largest connected component of the bonded contacts) and coordination "
    "(bonded contacts)) of the initial state, every N steps and at the end of each run, plus "
    "the time series <dir>/<prefix>.pvd. All files are written atomically.",
    {integer("every", 1000, 1, 1e12, "steps between snapshots"),
     text("dir", "vtk", "output directory (created if missing)"),
     text("prefix", "particles", "file name prefix of the snapshots and the .pvd"),
     text("format", "binary", "DataArray encoding: base64 binary (smaller) or ascii",
          {"binary", "ascii"})},
    [](const Params& p) { return std::make_unique<VtkRecorder>(p); }}};

}  // namespace
}  // namespace agglo
