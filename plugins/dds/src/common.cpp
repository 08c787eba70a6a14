#include "common.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace tpsc::dds {

namespace {
// Large clouds are ~1.5-10 MB a sample: 64 kB datagrams instead of Cyclone's 14.7 kB cut the
// packets per cloud by 4, and a larger socket buffer keeps a burst of fragments from being
// dropped before the receive thread reads them (best-effort: one lost fragment loses the cloud).
// `max` only asks: a kernel with a lower net.core.rmem_max gives what it allows.
const char* kDefaults =
    "<CycloneDDS><Domain id=\"any\"><General><MaxMessageSize>65500B</MaxMessageSize>"
    "</General><Internal><SocketReceiveBufferSize min=\"default\" max=\"16MB\"/>"
    "</Internal></Domain></CycloneDDS>";
}  // namespace

std::string ros_topic(const std::string& name) {
  if (name.rfind("rt/", 0) == 0) return name;
  std::size_t i = 0;
  while (i < name.size() && name[i] == '/') ++i;
  return "rt/" + name.substr(i);
}

int resolve_domain(std::int64_t domain) {
  if (domain >= 0) return static_cast<int>(domain);
  if (const char* e = std::getenv("ROS_DOMAIN_ID")) {
    char* end = nullptr;
    const long v = std::strtol(e, &end, 10);
    if (end != e && *end == '\0' && v >= 0 && v <= 232) return static_cast<int>(v);
  }
  return 0;
}

double wall_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

dds_entity_t check(dds_entity_t rc, const std::string& what) {
  if (rc < 0) throw std::runtime_error(what + ": " + dds_strretcode(rc));
  return rc;
}

dds_entity_t make_participant(int domain, const std::string& config) {
  static std::mutex mu;
  static std::map<int, dds_entity_t> domains;  // process-wide: Cyclone has one per id
  {
    std::lock_guard<std::mutex> lock(mu);
    if (!domains.count(domain)) {
      std::string xml = kDefaults;
      if (const char* env = std::getenv("CYCLONEDDS_URI"); env && *env)
        xml += std::string(",") + env;
      if (!config.empty()) xml += "," + config;
      const dds_entity_t d = dds_create_domain(static_cast<dds_domainid_t>(domain), xml.c_str());
      // PRECONDITION_NOT_MET: the domain exists already in this process (created by someone
      // else's participant): use it as it is.
      if (d < 0 && d != DDS_RETCODE_PRECONDITION_NOT_MET)
        throw std::runtime_error("DDS domain " + std::to_string(domain) + ": cannot create it (" +
                                 dds_strretcode(d) +
                                 "); check the Cyclone DDS configuration (config, "
                                 "$CYCLONEDDS_URI)");
      domains[domain] = d;
    }
  }
  return check(dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr),
               "DDS domain " + std::to_string(domain) + ": cannot create a participant");
}

dds_qos_t* sensor_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 5);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  return q;
}

dds_qos_t* default_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  return q;
}

dds_qos_t* static_tf_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  return q;
}

builtin_interfaces_msg_dds__Time_ to_time(double stamp) {
  builtin_interfaces_msg_dds__Time_ t{};
  double sec = std::floor(stamp);
  auto ns = static_cast<long long>(std::llround((stamp - sec) * 1e9));
  if (ns >= 1000000000LL) {
    sec += 1;
    ns -= 1000000000LL;
  }
  t.sec = static_cast<std::int32_t>(sec);
  t.nanosec = static_cast<std::uint32_t>(ns);
  return t;
}

double from_time(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<double>(t.sec) + 1e-9 * static_cast<double>(t.nanosec);
}

std::string foreign_type_on(dds_entity_t participant, const std::string& topic,
                            const std::string& type_name, double wait_s) {
  Entity reader(
      dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr));
  if (reader.get() < 0) return "";
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  for (;;) {
    void* samples[16] = {};
    dds_sample_info_t infos[16];
    const dds_return_t n = dds_read(reader.get(), samples, infos, 16, 16);
    std::string foreign;
    bool same = false;
    for (dds_return_t k = 0; k < n; ++k) {
      if (!infos[k].valid_data) continue;
      const auto* ep = static_cast<const dds_builtintopic_endpoint_t*>(samples[k]);
      if (!ep->topic_name || topic != ep->topic_name) continue;
      if (ep->type_name && type_name != ep->type_name)
        foreign = ep->type_name;
      else
        same = true;
    }
    if (n > 0) dds_return_loan(reader.get(), samples, n);
    if (!foreign.empty()) return foreign;
    if (same || std::chrono::steady_clock::now() >= until) return "";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace tpsc::dds
