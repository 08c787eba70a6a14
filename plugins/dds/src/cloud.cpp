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

bool read_cloud(const CloudMessage& m, sdk::PointCloud& out, std::string& why) {
  why = check_cloud(m);
  if (!why.empty()) return false;
  const std::uint32_t ox = find_field(m, "x")->offset, oy = find_field(m, "y")->offset,
                      oz = find_field(m, "z")->offset;
  const auto* cf = color_field(m);
  out.frame_id = m.frame_id;
  out.stamp = m.stamp;
  out.xyz.clear();
  out.rgb.clear();
  out.normal.clear();
  out.sensor.clear();
  const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
  out.xyz.reserve(3 * n);
  if (cf) out.rgb.reserve(3 * n);
  // No points in a row: no rows to walk either (a width-0 message may claim 4 G empty rows).
  const std::uint32_t rows = m.width == 0 ? 0 : m.height;
  for (std::uint32_t r = 0; r < rows; ++r) {
    const std::uint8_t* row = m.data + static_cast<std::size_t>(r) * m.row_step;
    for (std::uint32_t c = 0; c < m.width; ++c) {
      const std::uint8_t* p = row + static_cast<std::size_t>(c) * m.point_step;
      float x, y, z;
      std::memcpy(&x, p + ox, 4);
      std::memcpy(&y, p + oy, 4);
      std::memcpy(&z, p + oz, 4);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
      out.xyz.insert(out.xyz.end(), {x, y, z});
      if (cf) {
        std::uint32_t v;  // packed 0x00RRGGBB, as a float's bits or as a uint32
        std::memcpy(&v, p + cf->offset, 4);
        out.rgb.insert(out.rgb.end(), {static_cast<std::uint8_t>((v >> 16) & 0xff),
                                       static_cast<std::uint8_t>((v >> 8) & 0xff),
                                       static_cast<std::uint8_t>(v & 0xff)});
      }
    }
  }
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
