#include "hetsim/checkpoint.h"

#include <bit>
#include <cstring>
#include <fstream>
#include <type_traits>

#include "host/bounded_file.h"
#include "host/errors.h"

namespace hetsim {
namespace {

static_assert(std::endian::native == std::endian::little, "the checkpoint format is little-endian");

constexpr char kMagic[8] = {'H', 'S', 'C', 'H', 'E', 'C', 'K', 'P'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8 + 8 + 8;

// FNV-1a, 64 bits: the scene's identity over its serialised fields, and the
// payload's checksum.
std::uint64_t fnv1a(std::string_view bytes) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  for (const unsigned char c : bytes) hash = (hash ^ c) * 0x100000001b3ull;
  return hash;
}

class Writer {
 public:
  template <class T>
  void value(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const std::size_t at = out.size();
    out.resize(at + sizeof v);
    std::memcpy(out.data() + at, &v, sizeof v);
  }
  template <class T>
  void values(const std::vector<T>& v) {
    value(std::uint64_t(v.size()));
    const std::size_t at = out.size();
    out.resize(at + v.size() * sizeof(T));
    if (!v.empty()) std::memcpy(out.data() + at, v.data(), v.size() * sizeof(T));
  }
  std::string out;
};

// Reads what Writer wrote; a read past the end means a truncated payload
// (the checksum catches most, a length field cut to fit does not).
class Reader {
 public:
  Reader(std::string_view bytes, const std::string& source) : bytes_(bytes), source_(source) {}
  template <class T>
  T value() {
    T v;
    need(sizeof v);
    std::memcpy(&v, bytes_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  template <class T>
  std::vector<T> values() {
    const std::uint64_t n = value<std::uint64_t>();
    if (n > (bytes_.size() - at_) / sizeof(T)) truncated();
    std::vector<T> v(n);
    if (n) std::memcpy(v.data(), bytes_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
    return v;
  }
  void finish() const {
    if (at_ != bytes_.size())
      throw Error(source_ + ": checkpoint payload has " + std::to_string(bytes_.size() - at_) + " bytes past its end");
  }

 private:
  void need(std::size_t n) {
    if (n > bytes_.size() - at_) truncated();
  }
  [[noreturn]] void truncated() const { throw Error(source_ + ": checkpoint is truncated (its payload ends early)"); }
  std::string_view bytes_;
  std::size_t at_ = 0;
  const std::string& source_;
};

// Field by field, so that no padding byte enters the identity.
void hash_motion(Writer& h, const std::optional<WallMotion>& m) {
  h.value(std::uint8_t(m.has_value()));
  if (!m) return;
  h.value(m->pivot);
  h.value(m->velocity);
  h.value(m->angular_velocity);
  h.value(m->translation_amplitude);
  h.value(m->rotation_amplitude);
  h.value(m->period);
  h.value(m->phase);
}

void write_motion(Writer& w, const std::optional<WallMotion>& m) {
  w.value(std::uint8_t(m.has_value()));
  w.value(m.value_or(WallMotion{}));
}

std::string hex(std::uint64_t v) {
  char text[19];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(v));
  return text;
}

}  // namespace

std::uint64_t scene_identity(const Scene& scene, const PhysicsParams& physics) {
  Writer h;
  h.value(scene.domain_min);
  h.value(scene.domain_max);
  h.value(scene.gravity);
  h.value(std::uint8_t(scene.dt.has_value()));
  h.value(scene.dt.value_or(0.0f));
  h.value(scene.material);
  h.value(std::uint64_t(scene.walls.size()));
  for (const WallGroup& g : scene.walls) {
    h.values(g.segments);
    hash_motion(h, g.motion);
  }
  // scene.neighbour_skin is left out: it changes the cost, not the bits.
  h.value(scene.small_radius);
  h.value(scene.small_density);
  h.value(std::uint8_t(scene.fluid.has_value()));
  if (scene.fluid) {
    const FluidMaterial& f = *scene.fluid;
    h.value(f.solver);
    h.value(f.rest_density);
    h.value(f.smoothing);
    h.value(f.iterations);
    h.value(f.viscosity);
    h.value(f.relaxation);
    h.value(f.pressure_stiffness.value_or(-1.0f));
    h.value(f.near_pressure_stiffness.value_or(-1.0f));
  }
  h.values(scene.small);
  h.value(scene.large_density);
  h.values(scene.large);
  h.value(std::uint64_t(scene.bodies.size()));
  for (const RigidBody& b : scene.bodies) {
    h.value(b.shape);
    h.values(b.vertices);
    h.value(b.radius);
    h.value(b.position);
    h.value(b.angle);
    h.value(b.velocity);
    h.value(b.angular_velocity);
    h.value(b.density);
    h.value(b.friction);
    h.value(b.restitution);
  }
  // The derived physics: the same scene under other derivation rules (a
  // newer hetsim) is another run.
  h.value(physics.dt);
  h.value(physics.damping_ratio);
  h.value(physics.two_zeta_sqrt_k);
  h.value(physics.damping_offset);
  h.value(physics.stiffness);
  h.value(physics.friction);
  h.value(physics.small_mass);
  h.value(physics.damping_small_pair);
  h.value(physics.damping_small_wall);
  h.values(physics.large_mass);
  h.values(physics.damping_large_small);
  h.values(physics.damping_large_wall);
  return fnv1a(h.out);
}

std::string encode_checkpoint(const SimulationState& s, std::uint64_t identity) {
  Writer w;
  w.value(std::int64_t(s.step));
  w.value(s.time);
  w.values(s.small.position);
  w.values(s.small.velocity);
  w.values(s.small.id);
  w.values(s.small.angle);
  w.values(s.small.angular_velocity);
  w.values(s.small.contacts);
  w.values(s.large.position);
  w.values(s.large.velocity);
  w.values(s.large.angle);
  w.values(s.large.angular_velocity);
  w.values(s.large.contacts);
  w.values(s.pending_order);
  w.value(std::uint64_t(s.wall_motions.size()));
  for (const auto& m : s.wall_motions) write_motion(w, m);
  w.value(std::uint8_t(s.rigid));
  w.values(s.body_poses);
  w.value(s.pointer_radius);
  w.value(s.pointer_target);
  w.value(std::int32_t(s.dragged));
  w.value(s.drag_target);
  Writer file;
  file.out.append(kMagic, sizeof kMagic);
  file.value(kCheckpointVersion);
  file.value(std::uint32_t(0));
  file.value(identity);
  file.value(std::uint64_t(w.out.size()));
  file.value(fnv1a(w.out));
  return file.out + w.out;
}

namespace {

// The header's checks that need no payload: the magic, the version and the
// scene. Returns the payload's size and checksum.
struct Header {
  std::uint64_t payload_bytes, checksum, written_for;
};
Header read_header(std::string_view bytes, std::uint64_t identity, const std::string& source) {
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw Error(source + ": not a hetsim checkpoint (it does not start with \"HSCHECKP\")");
  if (bytes.size() < kHeaderBytes)
    throw Error(source + ": checkpoint is truncated (" + std::to_string(bytes.size()) + " bytes, its header alone is " +
                std::to_string(kHeaderBytes) + ")");
  Reader header(bytes.substr(sizeof kMagic, kHeaderBytes - sizeof kMagic), source);
  const auto version = header.value<std::uint32_t>();
  header.value<std::uint32_t>();
  Header h;
  h.written_for = header.value<std::uint64_t>();
  h.payload_bytes = header.value<std::uint64_t>();
  h.checksum = header.value<std::uint64_t>();
  if (version != kCheckpointVersion)
    throw Error(source + ": checkpoint format version " + std::to_string(version) + ", this hetsim reads version " +
                std::to_string(kCheckpointVersion));
  if (h.written_for != identity)
    throw Error(source + ": checkpoint belongs to another scene (scene identity " + hex(h.written_for) +
                ", this scene's is " + hex(identity) + ")");
  return h;
}

}  // namespace

SimulationState decode_checkpoint(std::string_view bytes, std::uint64_t identity, const std::string& source) {
  const Header header = read_header(bytes, identity, source);
  const std::uint64_t payload_bytes = header.payload_bytes, checksum = header.checksum;
  const std::string_view payload = bytes.substr(kHeaderBytes);
  if (payload.size() < payload_bytes)
    throw Error(source + ": checkpoint is truncated (" + std::to_string(bytes.size()) + " bytes, expected " +
                std::to_string(kHeaderBytes + payload_bytes) + ")");
  if (payload.size() > payload_bytes)
    throw Error(source + ": checkpoint has " + std::to_string(payload.size() - payload_bytes) +
                " bytes past its end (expected " + std::to_string(kHeaderBytes + payload_bytes) + ")");
  const std::uint64_t sum = fnv1a(payload);
  if (sum != checksum)
    throw Error(source + ": checkpoint is corrupted (payload checksum " + hex(sum) + ", header says " +
                hex(checksum) + ")");
  Reader r(payload, source);
  SimulationState s;
  s.step = r.value<std::int64_t>();
  s.time = r.value<double>();
  s.small.position = r.values<hs_float2>();
  s.small.velocity = r.values<hs_float2>();
  s.small.id = r.values<std::int32_t>();
  s.small.angle = r.values<float>();
  s.small.angular_velocity = r.values<float>();
  s.small.contacts = r.values<hs_contact>();
  s.large.position = r.values<hs_float2>();
  s.large.velocity = r.values<hs_float2>();
  s.large.angle = r.values<float>();
  s.large.angular_velocity = r.values<float>();
  s.large.contacts = r.values<hs_contact>();
  s.pending_order = r.values<std::uint32_t>();
  const auto walls = r.value<std::uint64_t>();
  if (walls > payload.size()) throw Error(source + ": checkpoint is truncated (its payload ends early)");
  for (std::uint64_t g = 0; g < walls; ++g) {
    const bool moves = r.value<std::uint8_t>() != 0;
    const WallMotion m = r.value<WallMotion>();
    s.wall_motions.push_back(moves ? std::optional<WallMotion>(m) : std::nullopt);
  }
  s.rigid = r.value<std::uint8_t>() != 0;
  s.body_poses = r.values<BodyPose>();
  s.pointer_radius = r.value<float>();
  s.pointer_target = r.value<std::array<float, 2>>();
  s.dragged = r.value<std::int32_t>();
  s.drag_target = r.value<std::array<float, 2>>();
  r.finish();
  return s;
}

void resume_from_checkpoint(Simulation& sim, const std::string& path) {
  const std::string source = cut_for_message(path, kMaxQuotedPath);
  // The most a checkpoint of this scene holds: the particles' arrays and a
  // pending order, the walls' motions and the bodies' poses (and a pointer).
  const Scene& scene = sim.scene();
  const std::size_t large_row = std::size_t(sim.physics().contacts_per_large) * sizeof(hs_contact);
  const std::size_t most = kHeaderBytes + 256 + (scene.small.size() * 24 + 8) * 2 +
                           scene.small.size() * (8 + HS_SMALL_CONTACTS * sizeof(hs_contact)) +
                           scene.large.size() * (24 + large_row) +
                           scene.walls.size() * (1 + sizeof(WallMotion)) +
                           (scene.bodies.size() + scene.walls.size() + 1) * sizeof(BodyPose);
  std::string bytes;
  try {
    bytes = read_bounded_file(path, most, "the checkpoint");
  } catch (const FileReadError& e) {
    // Too large for this scene, perhaps another scene's: the header says.
    std::ifstream in(path, std::ios::binary);
    char header[kHeaderBytes];
    if (in.read(header, sizeof header)) read_header({header, sizeof header}, sim.scene_identity(), source);
    throw Error(source + ": " + e.what());
  }
  const SimulationState state = decode_checkpoint(bytes, sim.scene_identity(), source);
  try {
    sim.restore(state);
  } catch (const Error& e) {
    throw Error(source + ": checkpoint does not fit the scene: " + e.what());
  }
}

}  // namespace hetsim
