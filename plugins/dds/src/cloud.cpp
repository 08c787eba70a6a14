// sensor_msgs/PointCloud2 <-> sdk::PointCloud, and the publishers of `tpsc publish`.
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "common.h"

namespace tpsc::dds {

namespace {
int datatype_size(std::uint8_t t) {
  switch (t) {
    case 1:  // INT8
    case 2:  // UINT8
      return 1;
    case 3:  // INT16
    case 4:  // UINT16
      return 2;
    case 5:  // INT32
    case 6:  // UINT32
    case 7:  // FLOAT32
      return 4;
    case 8:  // FLOAT64
      return 8;
    default:
      return 0;
  }
}
constexpr std::uint8_t kFloat32 = 7, kUint32 = 6;

const CloudMessage::Field* find_field(const CloudMessage& m, const char* name) {
  for (const auto& f : m.fields)
    if (f.name == name) return &f;
  return nullptr;
}
const CloudMessage::Field* color_field(const CloudMessage& m) {
  const auto* f = find_field(m, "rgb");
  if (!f) f = find_field(m, "rgba");
  if (f && (f->datatype == kFloat32 || f->datatype == kUint32) && f->count >= 1) return f;
  return nullptr;
}
}  // namespace

std::string check_cloud(const CloudMessage& m) {
  if (m.is_bigendian) return "big-endian data is not supported";
  for (const char* axis : {"x", "y", "z"}) {
    const auto* f = find_field(m, axis);
    if (!f) return std::string("no field '") + axis + "'";
    if (f->datatype != kFloat32)
      return std::string("field '") + axis + "' is datatype " + std::to_string(f->datatype) +
             ", not FLOAT32 (7)";
  }
  for (const auto& f : m.fields) {
    const int size = datatype_size(f.datatype);
    if (size == 0)
      return "field '" + f.name + "' has unknown datatype " + std::to_string(f.datatype);
    const std::uint64_t end = f.offset + static_cast<std::uint64_t>(size) * std::max(1u, f.count);
    if (end > m.point_step)
      return "field '" + f.name + "' ends at byte " + std::to_string(end) + ", past point_step " +
             std::to_string(m.point_step);
  }
  const std::uint64_t points = static_cast<std::uint64_t>(m.width) * m.height;
  if (points > 0 && static_cast<std::uint64_t>(m.row_step) < std::uint64_t{m.width} * m.point_step)
    return "row_step " + std::to_string(m.row_step) + " < width " + std::to_string(m.width) +
           " * point_step " + std::to_string(m.point_step);
  const std::uint64_t want = static_cast<std::uint64_t>(m.row_step) * m.height;
  if (m.data_size != want)
    return "data holds " + std::to_string(m.data_size) +
           " bytes, row_step * height = " + std::to_string(want);
  return "";
}

namespace {
// A little-endian XCDR1 reader over one buffer; alignment is relative to the data after the
// 4-byte encapsulation header. Every read checks the bounds; the first failure sticks.
class CdrReader {
 public:
  CdrReader(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  bool ok() const { return ok_; }
  std::uint32_t u32() {
    align(4);
    std::uint32_t v = 0;
    if (take(4)) std::memcpy(&v, p_ + pos_ - 4, 4);
    return v;
  }
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
  std::uint8_t u8() { return take(1) ? p_[pos_ - 1] : 0; }
  std::string str() {  // length including the terminating NUL, then the bytes
    const std::uint32_t len = u32();
    if (!take(len)) return {};
    const char* c = reinterpret_cast<const char*>(p_ + pos_ - len);
    return std::string(c, len > 0 && c[len - 1] == '\0' ? len - 1 : len);
  }
  const std::uint8_t* bytes(std::uint32_t& len) {
    len = u32();
    return take(len) ? p_ + pos_ - len : nullptr;
  }
  std::size_t left() const { return ok_ ? n_ - pos_ : 0; }

 private:
  void align(std::size_t a) {
    const std::size_t aligned = (pos_ + a - 1) / a * a;
    if (aligned > n_) ok_ = false;
    if (ok_) pos_ = aligned;
  }
  bool take(std::size_t k) {
    if (!ok_ || k > n_ - pos_) ok_ = false;
    if (ok_) pos_ += k;
    return ok_;
  }
  const std::uint8_t* p_;
  std::size_t n_, pos_ = 0;
  bool ok_ = true;
};

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  std::uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// x, y, z (and the packed colour) of each point with finite coordinates, written through raw
// pointers into arrays sized for every point, then cut to the points kept: one pass, no per-point
// capacity check. Returns the number kept.
std::size_t copy_points(const CloudMessage& m, std::uint32_t ox, std::uint32_t oy, std::uint32_t oz,
                        const CloudMessage::Field* cf, float* xyz, std::uint8_t* rgb) {
  std::size_t k = 0;
  // No points in a row: no rows to walk either (a width-0 message may claim 4 G empty rows).
  const std::uint32_t rows = m.width == 0 ? 0 : m.height;
  const bool packed_xyz = ox == 0 && oy == 4 && oz == 8;  // the usual layout: one 12-byte copy
  for (std::uint32_t r = 0; r < rows; ++r) {
    const std::uint8_t* p = m.data + static_cast<std::size_t>(r) * m.row_step;
    for (std::uint32_t c = 0; c < m.width; ++c, p += m.point_step) {
      float* out = xyz + 3 * k;
      if (packed_xyz) {
        std::memcpy(out, p, 12);
      } else {
        std::memcpy(out, p + ox, 4);
        std::memcpy(out + 1, p + oy, 4);
        std::memcpy(out + 2, p + oz, 4);
      }
      if (!std::isfinite(out[0]) || !std::isfinite(out[1]) || !std::isfinite(out[2])) continue;
      if (cf) {
        std::uint32_t v;  // packed 0x00RRGGBB, as a float's bits or as a uint32
        std::memcpy(&v, p + cf->offset, 4);
        rgb[3 * k] = static_cast<std::uint8_t>((v >> 16) & 0xff);
        rgb[3 * k + 1] = static_cast<std::uint8_t>((v >> 8) & 0xff);
        rgb[3 * k + 2] = static_cast<std::uint8_t>(v & 0xff);
      }
      ++k;
    }
  }
  return k;
}
}  // namespace

bool cloud_from_cdr(const std::uint8_t* cdr, std::size_t size, CloudMessage& m, std::string& why) {
  // Encapsulation identifier 0x0001: CDR little endian (XCDR1); options follow, ignored.
  if (size < 4 || cdr[0] != 0x00 || cdr[1] != 0x01 || !host_is_little_endian()) {
    why = "not little-endian XCDR1";
    return false;
  }
  CdrReader r(cdr + 4, size - 4);
  const std::int32_t sec = r.i32();
  const std::uint32_t nanosec = r.u32();
  m.stamp = static_cast<double>(sec) + 1e-9 * static_cast<double>(nanosec);
  m.frame_id = r.str();
  m.height = r.u32();
  m.width = r.u32();
  const std::uint32_t nfields = r.u32();
  if (nfields > r.left() / 13) {  // a PointField takes at least 13 bytes
    why = "PointCloud2 CDR: " + std::to_string(nfields) + " fields in " + std::to_string(r.left()) +
          " bytes";
    return false;
  }
  m.fields.clear();
  for (std::uint32_t f = 0; f < nfields && r.ok(); ++f) {
    CloudMessage::Field pf;
    pf.name = r.str();
    pf.offset = r.u32();
    pf.datatype = r.u8();
    pf.count = r.u32();
    m.fields.push_back(std::move(pf));
  }
  m.is_bigendian = r.u8() != 0;
  m.point_step = r.u32();
  m.row_step = r.u32();
  std::uint32_t len = 0;
  m.data = r.bytes(len);
  m.data_size = len;
  m.is_dense = r.u8() != 0;
  if (!r.ok()) {
    why = "PointCloud2 CDR ends early (" + std::to_string(size) + " bytes)";
    return false;
  }
  return true;
}

bool read_cloud(const CloudMessage& m, sdk::PointCloud& out, std::string& why) {
  why = check_cloud(m);
  if (!why.empty()) return false;
  const auto* cf = color_field(m);
  out.frame_id = m.frame_id;
  out.stamp = m.stamp;
  out.normal.clear();
  out.sensor.clear();
  const std::size_t n = m.width == 0 ? 0 : static_cast<std::size_t>(m.width) * m.height;
  out.xyz.resize(3 * n);
  out.rgb.resize(cf ? 3 * n : 0);
  const std::size_t kept =
      copy_points(m, find_field(m, "x")->offset, find_field(m, "y")->offset,
                  find_field(m, "z")->offset, cf, out.xyz.data(), cf ? out.rgb.data() : nullptr);
  out.xyz.resize(3 * kept);
  if (cf) out.rgb.resize(3 * kept);
  out.viewpoints = {{0.f, 0.f, 0.f}};
  return true;
}

// ---------------------------------------------------------------- publishers
struct CloudPublisher::Impl {
  Entity participant, topic, writer;
  std::string name;
  std::vector<std::uint8_t> data;  // the message's point buffer, reused
  void write(const CloudMessage& m) {
    sensor_msgs_msg_dds__PointField_ fields[16];
    const std::size_t nf = std::min<std::size_t>(m.fields.size(), 16);
    for (std::size_t i = 0; i < nf; ++i) {
      fields[i].name = const_cast<char*>(m.fields[i].name.c_str());
      fields[i].offset = m.fields[i].offset;
      fields[i].datatype = m.fields[i].datatype;
      fields[i].count = m.fields[i].count;
    }
    sensor_msgs_msg_dds__PointCloud2_ msg{};
    msg.header.stamp = to_time(m.stamp);
    msg.header.frame_id = const_cast<char*>(m.frame_id.c_str());
    msg.height = m.height;
    msg.width = m.width;
    msg.fields._buffer = fields;
    msg.fields._length = msg.fields._maximum = static_cast<std::uint32_t>(nf);
    msg.fields._release = false;
    msg.is_bigendian = m.is_bigendian;
    msg.point_step = m.point_step;
    msg.row_step = m.row_step;
    msg.data._buffer = const_cast<std::uint8_t*>(m.data);
    msg.data._length = msg.data._maximum = static_cast<std::uint32_t>(m.data_size);
    msg.data._release = false;
    msg.is_dense = m.is_dense;
    check(dds_write(writer.get(), &msg), name + ": cannot write");
  }
};

CloudPublisher::CloudPublisher(int domain, const std::string& topic, const std::string& config)
    : impl_(std::make_unique<Impl>()) {
  impl_->name = ros_topic(topic);
  impl_->participant = Entity(make_participant(domain, config));
  impl_->topic = Entity(
      check(dds_create_topic(impl_->participant.get(), &sensor_msgs_msg_dds__PointCloud2__desc,
                             impl_->name.c_str(), nullptr, nullptr),
            impl_->name + ": cannot create the topic"));
  dds_qos_t* q = sensor_qos();
  impl_->writer =
      Entity(check(dds_create_writer(impl_->participant.get(), impl_->topic.get(), q, nullptr),
                   impl_->name + ": cannot create a writer"));
  dds_delete_qos(q);
}
CloudPublisher::~CloudPublisher() = default;

void CloudPublisher::publish(const sdk::PointCloud& cloud, double stamp,
                             const std::string& frame_id) {
  const bool colors = cloud.has_colors();
  const std::uint32_t step = colors ? 16 : 12;
  const std::size_t n = cloud.size();
  auto& d = impl_->data;
  d.resize(n * step);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* p = d.data() + i * step;
    std::memcpy(p, &cloud.xyz[3 * i], 12);
    if (colors) {
      const std::uint32_t v = (std::uint32_t{cloud.rgb[3 * i]} << 16) |
                              (std::uint32_t{cloud.rgb[3 * i + 1]} << 8) | cloud.rgb[3 * i + 2];
      std::memcpy(p + 12, &v, 4);
    }
  }
  CloudMessage m;
  m.stamp = stamp;
  m.frame_id = frame_id;
  m.height = 1;
  m.width = static_cast<std::uint32_t>(n);
  m.point_step = step;
  m.row_step = static_cast<std::uint32_t>(n * step);
  m.fields = {{"x", 0, kFloat32, 1}, {"y", 4, kFloat32, 1}, {"z", 8, kFloat32, 1}};
  if (colors) m.fields.push_back({"rgb", 12, kFloat32, 1});
  m.data = d.data();
  m.data_size = d.size();
  impl_->write(m);
}

void CloudPublisher::publish_raw(const CloudMessage& m) { impl_->write(m); }

int CloudPublisher::matched_readers() const {
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(impl_->writer.get(), &st) < 0) return 0;
  return static_cast<int>(st.current_count);
}
const std::string& CloudPublisher::topic() const { return impl_->name; }

struct PoseStampedPublisher::Impl {
  Entity participant, topic, writer;
};
PoseStampedPublisher::PoseStampedPublisher(int domain, const std::string& topic,
                                           const std::string& config)
    : impl_(std::make_unique<Impl>()) {
  const std::string name = ros_topic(topic);
  impl_->participant = Entity(make_participant(domain, config));
  impl_->topic = Entity(
      check(dds_create_topic(impl_->participant.get(), &geometry_msgs_msg_dds__PoseStamped__desc,
                             name.c_str(), nullptr, nullptr),
            name + ": cannot create the topic"));
  dds_qos_t* q = default_qos();
  impl_->writer =
      Entity(check(dds_create_writer(impl_->participant.get(), impl_->topic.get(), q, nullptr),
                   name + ": cannot create a writer"));
  dds_delete_qos(q);
}
PoseStampedPublisher::~PoseStampedPublisher() = default;
void PoseStampedPublisher::publish(const sdk::Pose& pose, double stamp,
                                   const std::string& frame_id) {
  geometry_msgs_msg_dds__PoseStamped_ m{};
  m.header.stamp = to_time(stamp);
  m.header.frame_id = const_cast<char*>(frame_id.c_str());
  m.pose.position = {pose.t[0], pose.t[1], pose.t[2]};
  m.pose.orientation = {pose.q[0], pose.q[1], pose.q[2], pose.q[3]};
  check(dds_write(impl_->writer.get(), &m), "cannot write a PoseStamped");
}

}  // namespace tpsc::dds
