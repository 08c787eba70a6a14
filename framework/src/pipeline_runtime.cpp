// Pipelines, the runtime: an executor that instantiates the nodes, runs them frame by frame
// (prefetch, stamps, deadlines, fault counts), calls finish() on every exit path and reports
// (metrics.json, the timing table).
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <boost/filesystem.hpp>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "pipeline_def.h"
#include "tpsc/sdk/stream_stats.h"

namespace tpsc::fw::detail {

namespace {

namespace bfs = boost::filesystem;
using Clock = std::chrono::steady_clock;
using Packets = std::map<std::string, sdk::FrameIO::Packet>;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
double s_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void set_nested(nlohmann::json& obj, const std::string& dotted, nlohmann::json value) {
  nlohmann::json* cur = &obj;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', start);
    const std::string part = dotted.substr(start, dot == std::string::npos ? dot : dot - start);
    if (!cur->is_object()) *cur = nlohmann::json::object();
    if (dot == std::string::npos) {
      (*cur)[part] = std::move(value);
      return;
    }
    cur = &(*cur)[part];
    start = dot + 1;
  }
}

// The frame's stamp (docs/architecture.md, "Stamps"): the first Source in execution order that
// sets FrameIO::stamp to another value than the one it was handed sets it for every node after
// it in that order; before that (and when no source sets one) it is the host's fallback stamp.
struct FrameStamp {
  double value = 0.0;
  int rank = std::numeric_limits<int>::max();  // of the source that set it; max: none yet
  bool degraded = false;                       // a non-finite estimate was dropped on this frame
};

// What one process() call left: go on, the source is exhausted, skip the frame, or (live) no
// frame yet.
enum class Step { Ok, Exhausted, Skip, Idle };

// A frame of the prefetched nodes, as their thread left it for the frame loop.
struct Fetched {
  int frame = 0;
  bool exhausted = false, interrupted = false, skipped = false;
  std::size_t ran = 0;  // prefetched nodes that ran (all of them unless skipped)
  std::exception_ptr error;
  std::vector<Packets> outputs;  // by node index; only the prefetched nodes' entries are used
  std::vector<double> ms;
  FrameStamp stamp;  // as the prefetched sources left it
};

// The prefetch thread and its queue. Destroyed on every exit path of the frame loop: stops and
// joins the thread before finish() runs.
struct Prefetcher {
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Fetched> queue;
  bool quit = false;
  std::thread thread;
  ~Prefetcher() {
    {
      std::lock_guard<std::mutex> lock(mu);
      quit = true;
    }
    cv.notify_all();
    if (thread.joinable()) thread.join();
  }
  // Blocks while `depth` frames wait; false when the loop quit.
  bool push(Fetched f, int depth) {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return quit || static_cast<int>(queue.size()) < depth; });
    if (quit) return false;
    queue.push_back(std::move(f));
    lock.unlock();
    cv.notify_all();
    return true;
  }
  Fetched pop() {
    Fetched f;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return !queue.empty(); });
      f = std::move(queue.front());
      queue.pop_front();
    }
    cv.notify_all();
    return f;
  }
};

// Faults the scheduler caught (docs/reliability.md, "Fault injection"); counted under
// metrics.json "faults". Touched by the frame loop and the prefetch thread: under mu.
struct Faults {
  std::mutex mu;
  std::vector<int> deadline_missed, nonfinite;
  int frames_skipped = 0, frames_degraded = 0, stamp_not_increasing = 0;
  int count(std::vector<int>& v, int i) {  // the count before this one
    std::lock_guard<std::mutex> lock(mu);
    return v[i]++;
  }
};

// The threads that run one frame's independent nodes (`parallel: N`): N - 1 workers beside the
// frame loop's own thread, which works too. Per frame: `left` counts, per node, the nodes it
// still waits for; a node whose count reaches 0 is ready. Once a node fails, misses its deadline
// or ends the run (`stopped`), no other node of the frame starts, and the frame ends when the
// running ones return. Destroyed on every exit path of the frame loop: joins the workers before
// finish() runs.
struct Branches {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::thread> workers;
  bool quit = false;
  std::uint64_t generation = 0;  // frames handed out; a worker joins the newest
  // The frame at hand.
  int frame = 0;
  std::deque<int> ready;
  std::vector<int> left;
  int pending = 0, running = 0;  // nodes not finished, nodes in process()
  bool stopped = false;
  Step step = Step::Ok;        // Exhausted/Idle when a source ended the frame
  bool skip = false;           // a deadline missed or a stamp refused
  bool stamp_checked = false;  // stamp_ok's, for end_frame
  FrameStamp stamp;
  std::exception_ptr error;  // of the failed node first in execution order
  int error_rank = 0;
  bool done() const { return stopped ? running == 0 : pending == 0; }
  ~Branches() {
    {
      std::lock_guard<std::mutex> lock(mu);
      quit = true;
    }
    cv.notify_all();
    for (auto& t : workers) t.join();
  }
};

class Executor {
 public:
  explicit Executor(const PipelineDef& def);
  RunResult run();

 private:
  void make_output_dir();
  void instantiate_nodes();
  Step run_node(int i, int frame, Packets& out, const std::vector<Packets>* now, double& ms,
                FrameStamp& stamp);
  void gather_inputs(int i, const std::vector<Packets>& now, sdk::FrameIO& io) const;
  void check_outputs(int i, int frame, sdk::FrameIO& io) const;
  void drop_nonfinite(int i, int frame, sdk::FrameIO& io, FrameStamp& stamp);
  bool missed_deadline(int i, int frame, double ms);
  void plan_prefetch();
  void prefetch_thread(Prefetcher& pf);
  bool stamp_ok(const FrameStamp& st, int frame, bool& checked);
  void frame_loop();
  void plan_parallel();
  void start_branches(Branches& b);
  void branch_worker(Branches& b);
  void work_on_frame(Branches& b, std::unique_lock<std::mutex>& lock);
  void node_done(Branches& b, int i, Step st, double ms, const FrameStamp& st_after);
  void node_failed(Branches& b, int i, std::exception_ptr error);
  std::vector<std::set<int>> frame_dependencies() const;
  bool one_chain(const std::vector<std::set<int>>& before) const;
  Step run_frame_parallel(Branches& b, int frame, FrameStamp& stamp, bool& skip,
                          bool& stamp_checked);
  Step run_frame_sequential(int frame, FrameStamp& stamp, bool& skip, bool& stamp_checked);
  bool take_prefetched(Prefetcher& pf, int frame, FrameStamp& stamp, bool& skip,
                       bool& stamp_checked);
  void end_frame(int frame, bool stamp_checked, const FrameStamp& stamp);
  void print_progress(Clock::time_point t_loop);
  void finish_all();
  nlohmann::json faults_json();
  nlohmann::json metrics_json(RunResult& result);
  void write_metrics(const RunResult& result);
  void print_table(const RunResult& result) const;
  double steady_fps() const {
    return frames_done_ > 1 && loop_s_ > first_s_ ? (frames_done_ - 1) / (loop_s_ - first_s_) : 0.0;
  }

  const PipelineDef& m_;
  const RunOptions& opt_;
  const std::size_t n_;
  ProcessHost& host_ = ProcessHost::instance();
  const Clock::time_point t_start_ = Clock::now();
  sdk::Config base_;
  std::vector<Created> created_;
  std::vector<std::shared_ptr<sdk::Node>> inst_;
  std::vector<std::vector<int>> inputs_of_;  // connection indices, by node
  std::vector<int> rank_;                    // position in the execution order, by node
  std::vector<std::set<std::string>> delayed_ports_;
  std::vector<double> deadline_;
  std::vector<char> deadline_fails_;
  std::vector<int> calls_;               // process() calls per node (never two of one node at once)
  std::vector<sdk::StreamStats> times_;  // per node; bounded, so a run of days holds no more
  std::vector<Packets> cur_, prev_;
  Faults faults_;
  const std::string estimate_type_ = sdk::PortType<sdk::Estimate>::name;
  // Prefetch.
  int depth_ = 0, depth_used_ = 0;
  std::vector<int> ahead_;
  std::vector<char> is_ahead_;
  std::vector<std::string> ahead_names_;
  sdk::StreamStats waits_;  // how long the frame loop waited for each prefetched frame
  // Parallel branches: threads (1: none), and per frame-loop node the nodes that wait for it
  // within a frame and how many it waits for.
  int threads_ = 1;
  std::vector<std::vector<int>> waiting_on_;
  std::vector<int> waits_for_;
  std::vector<int> loop_nodes_;  // the frame loop's nodes, in execution order
  // The frame loop.
  bool tty_ = false, printed_progress_ = false;
  Clock::time_point last_progress_;
  std::optional<double> last_stamp_;
  int frames_done_ = 0;
  bool stopped_by_signal_ = false;  // live: the run ended on a stop request
  double loop_s_ = 0;
  double first_s_ = 0;  // end of frame 0 (the filter starts; no feedback from a previous frame)
  // The end.
  std::exception_ptr failure_;
  std::string error_text_;
  std::map<std::string, sdk::Report> reports_;
};

Executor::Executor(const PipelineDef& def)
    : m_(def),
      opt_(def.options),
      n_(def.nodes.size()),
      inst_(n_),
      inputs_of_(n_),
      rank_(n_, 0),
      delayed_ports_(n_),
      deadline_(n_, 0.0),
      deadline_fails_(n_, 0),
      calls_(n_, 0),
      times_(n_),
      cur_(n_),
      prev_(n_),
      is_ahead_(n_, 0) {
  faults_.deadline_missed.assign(n_, 0);
  faults_.nonfinite.assign(n_, 0);
  for (std::size_t i = 0; i < n_; ++i) {
    deadline_[i] = m_.nodes[i].deadline_ms.value_or(m_.deadline_ms.value_or(0.0));
    deadline_fails_[i] = m_.nodes[i].on_deadline.value_or(m_.on_deadline) == "fail";
  }
  for (std::size_t c = 0; c < m_.conns.size(); ++c)
    inputs_of_[m_.conns[c].to].push_back(static_cast<int>(c));
  // Ports read over a delayed edge: the only ones kept from the previous frame (the rest are
  // released at once, so that a source's buffers can be recycled).
  for (const auto& c : m_.conns)
    if (c.delay) delayed_ports_[c.from].insert(c.from_port);
  for (std::size_t k = 0; k < m_.order.size(); ++k) rank_[m_.order[k]] = static_cast<int>(k);
  base_.seed = m_.seed;
  base_.pipeline_dir = m_.dir;
  base_.data_path = default_data_path(m_.dir);
  base_.host = &host_;
}

void Executor::make_output_dir() {
  if (opt_.out_dir.empty()) return;
  boost::system::error_code ec;
  bfs::create_directories(opt_.out_dir, ec);
  if (ec || !bfs::is_directory(opt_.out_dir))
    throw RuntimeError("cannot create output directory '" + opt_.out_dir + "': " + ec.message());
  base_.out_dir = bfs::absolute(opt_.out_dir).lexically_normal().string();
}

void Executor::instantiate_nodes() {
  for (int i : m_.order) {
    const NodeDef& d = m_.nodes[i];
    auto c = instantiate(*d.resolved, d.name, base_, created_);
    inst_[i] = std::dynamic_pointer_cast<sdk::Node>(c);
    if (!inst_[i])
      throw RuntimeError(d.resolved->what + ": the component does not implement sdk::Node");
  }
  // Process-wide state is the host's: what the components asked for in configure() is applied
  // once, before the first frame.
  host_.apply_memory_policy(m_.memory);
}

void Executor::gather_inputs(int i, const std::vector<Packets>& now, sdk::FrameIO& io) const {
  for (int ci : inputs_of_[i]) {
    const Connection& c = m_.conns[ci];
    const auto& src = c.delay ? prev_[c.from] : now[c.from];
    auto it = src.find(c.from_port);
    if (it != src.end() && it->second.data) io.inputs()[c.to_port] = it->second;
  }
}

void Executor::check_outputs(int i, int frame, sdk::FrameIO& io) const {
  const NodeDef& d = m_.nodes[i];
  for (const auto& [port, pkt] : io.outputs()) {
    const sdk::PortSpec* ps = nullptr;
    for (const auto& p : d.resolved->info->outputs)
      if (p.name == port) ps = &p;
    if (!ps)
      throw RuntimeError(fmt::format("node '{}' (type {}) wrote undeclared output '{}' on frame {}",
                                     d.name, d.spec.type, port, frame));
    if (pkt.data && pkt.type != ps->type)
      throw RuntimeError(
          fmt::format("node '{}' (type {}) wrote {} to output '{}' declared as {} on frame {}",
                      d.name, d.spec.type, pkt.type, port, ps->type, frame));
  }
}

// A pose with NaN/inf reaches no node: the estimate is dropped, the frame is degraded.
void Executor::drop_nonfinite(int i, int frame, sdk::FrameIO& io, FrameStamp& stamp) {
  const NodeDef& d = m_.nodes[i];
  for (auto it = io.outputs().begin(); it != io.outputs().end();) {
    const auto& pkt = it->second;
    if (!pkt.data || pkt.type != estimate_type_ ||
        sdk::is_finite(static_cast<const sdk::Estimate*>(pkt.data.get())->world_from_object)) {
      ++it;
      continue;
    }
    if (faults_.count(faults_.nonfinite, i) == 0)
      spdlog::warn(
          "node '{}' (type {}) output a non-finite pose on '{}' on frame {}: the "
          "estimate is dropped, the frame counted as degraded (metrics.json faults)",
          d.name, d.spec.type, it->first, frame);
    stamp.degraded = true;
    it = io.outputs().erase(it);
  }
}

// The deadline is checked when process() returns (a node is never preempted); a node's first
// call (allocation, warm-up, no estimate yet) is not held to it. True: skip the frame.
bool Executor::missed_deadline(int i, int frame, double ms) {
  if (!(deadline_[i] > 0 && calls_[i] > 1 && ms > deadline_[i])) return false;
  const NodeDef& d = m_.nodes[i];
  if (deadline_fails_[i])
    throw RuntimeError(fmt::format(
        "node '{}' (type {}) missed its deadline on frame {}: {:.1f} ms > deadline_ms {:g} "
        "(on_deadline: fail)",
        d.name, d.spec.type, frame, ms, deadline_[i]));
  if (faults_.count(faults_.deadline_missed, i) == 0)
    spdlog::warn(
        "node '{}' (type {}) missed its deadline on frame {}: {:.1f} ms > "
        "deadline_ms {:g}; the frame is skipped (on_deadline: skip)",
        d.name, d.spec.type, frame, ms, deadline_[i]);
  return true;
}

// One node on one frame: process(), errors named, outputs checked, the deadline held. Runs on
// the main thread or, for prefetched nodes, on theirs.
Step Executor::run_node(int i, int frame, Packets& out, const std::vector<Packets>* now, double& ms,
                        FrameStamp& stamp) {
  const NodeDef& d = m_.nodes[i];
  sdk::FrameIO io;
  io.index = frame;
  io.stamp = stamp.rank < rank_[i] ? stamp.value : host_.fallback_stamp(frame);
  const double handed = io.stamp;
  if (now) gather_inputs(i, *now, io);
  const auto t0 = Clock::now();
  bool ok = true;
  try {
    ok = inst_[i]->process(io);
  } catch (const std::exception& e) {
    throw RuntimeError(one_line(fmt::format("node '{}' (type {}) failed on frame {}: {}", d.name,
                                            d.spec.type, frame, e.what())));
  } catch (...) {
    throw RuntimeError(fmt::format("node '{}' (type {}) failed on frame {}: unknown exception",
                                   d.name, d.spec.type, frame));
  }
  ms = ms_since(t0);
  ++calls_[i];
  if (d.resolved->info->kind == sdk::ComponentKind::Source) {
    if (!ok) return Step::Exhausted;
    if (m_.live && io.outputs().empty()) return Step::Idle;
    if (stamp.rank > rank_[i] && io.stamp != handed) {  // the source's own stamp wins
      stamp.value = io.stamp;
      stamp.rank = rank_[i];
    }
  }
  check_outputs(i, frame, io);
  drop_nonfinite(i, frame, io, stamp);
  out = std::move(io.outputs());
  return missed_deadline(i, frame, ms) ? Step::Skip : Step::Ok;
}

// Prefetch: Sources with no input at all (nothing of the frame loop, no feedback, reaches them),
// and every node all of whose inputs come from those over undelayed edges (e.g.
// tpsc.preprocessor.fuse after the source), run up to `depth` frames ahead in their own thread, in
// execution order, with the same frame indices and inputs as without it, so their outputs (and the
// run) are the same. A node with a delayed input (feedback) stays in the loop, and so does every
// node after a Source that stays in it: such a source may set the frame's stamp, which the nodes
// after it must see.
void Executor::plan_prefetch() {
  depth_ = m_.live ? 0 : opt_.prefetch ? *opt_.prefetch : m_.prefetch.value_or(kDefaultPrefetch);
  if (depth_ <= 0) return;
  for (int i : m_.order) {  // topological: upstream nodes are decided first
    const bool source = m_.nodes[i].resolved->info->kind == sdk::ComponentKind::Source;
    bool ok = !inputs_of_[i].empty() || source;
    for (int ci : inputs_of_[i])
      if (m_.conns[ci].delay || !is_ahead_[m_.conns[ci].from]) ok = false;
    if (source && !ok) break;
    if (ok) {
      ahead_.push_back(i);
      is_ahead_[i] = 1;
    }
  }
  if (ahead_.empty()) return;
  depth_used_ = depth_;
  for (int i : ahead_) ahead_names_.push_back(m_.nodes[i].name);
}

void Executor::prefetch_thread(Prefetcher& pf) {
  for (int frame = 0;; ++frame) {
    if (m_.frames && frame >= *m_.frames) return;
    Fetched f;
    f.frame = frame;
    f.outputs.resize(n_);
    f.ms.resize(ahead_.size());
    try {
      if (opt_.stop && opt_.stop->load()) {
        f.interrupted = true;
      } else {
        for (std::size_t k = 0; k < ahead_.size() && !f.exhausted && !f.skipped; ++k) {
          const int i = ahead_[k];
          const Step st = run_node(i, frame, f.outputs[i], &f.outputs, f.ms[k], f.stamp);
          f.exhausted = st == Step::Exhausted;
          f.skipped = st == Step::Skip;
          if (!f.exhausted) f.ran = k + 1;
        }
      }
    } catch (...) {
      f.error = std::current_exception();
    }
    const bool last = f.exhausted || f.interrupted || f.error;
    if (!pf.push(std::move(f), depth_) || last) return;
  }
}

// Stamps must increase: a frame whose source-set stamp is not after the last one accepted (a
// duplicate, a step back, NaN) is skipped before any node after that source sees it.
bool Executor::stamp_ok(const FrameStamp& st, int frame, bool& checked) {
  if (checked || st.rank == std::numeric_limits<int>::max()) return true;
  checked = true;
  if (std::isfinite(st.value) && (!last_stamp_ || st.value > *last_stamp_)) {
    last_stamp_ = st.value;
    return true;
  }
  if (faults_.stamp_not_increasing++ == 0)
    spdlog::warn(
        "frame {}: stamp {} is not after the previous frame's {}; the frame is "
        "skipped (metrics.json faults.stamp_not_increasing)",
        frame, st.value, last_stamp_ ? fmt::format("{}", *last_stamp_) : "(none)");
  return false;
}

// The prefetched nodes' outputs of `frame` into cur_; false when the sources are exhausted.
bool Executor::take_prefetched(Prefetcher& pf, int frame, FrameStamp& stamp, bool& skip,
                               bool& stamp_checked) {
  const auto w0 = Clock::now();
  Fetched f = pf.pop();
  waits_.add(ms_since(w0));
  if (f.error) std::rethrow_exception(f.error);
  if (f.interrupted) throw RuntimeError(fmt::format("interrupted on frame {}", frame));
  if (f.exhausted) return false;
  for (std::size_t k = 0; k < f.ran; ++k) {
    cur_[ahead_[k]] = std::move(f.outputs[ahead_[k]]);
    times_[ahead_[k]].add(f.ms[k]);
  }
  stamp = f.stamp;
  skip = f.skipped || !stamp_ok(stamp, frame, stamp_checked);
  return true;
}

// A frame that ran to the end: counted, its outputs become the previous frame's (only the ports
// read over delayed edges are kept).
void Executor::end_frame(int frame, bool stamp_checked, const FrameStamp& stamp) {
  // A frame no source stamped has the fallback stamp, which the next frame must pass too.
  const double fallback = host_.fallback_stamp(frame);
  if (!stamp_checked && (!last_stamp_ || fallback > *last_stamp_)) last_stamp_ = fallback;
  if (stamp.degraded) ++faults_.frames_degraded;
  ++frames_done_;
  std::swap(prev_, cur_);
  for (auto& c : cur_) c.clear();
  for (std::size_t i = 0; i < n_; ++i)
    for (auto it = prev_[i].begin(); it != prev_[i].end();)
      it = delayed_ports_[i].count(it->first) ? std::next(it) : prev_[i].erase(it);
}

void Executor::print_progress(Clock::time_point t_loop) {
  const auto now = Clock::now();
  const double since_start = std::chrono::duration<double>(now - t_loop).count();
  if (!opt_.progress || m_.live || !(tty_ || since_start > 2.0) ||
      std::chrono::duration<double>(now - last_progress_).count() < 1.0)
    return;
  last_progress_ = now;
  const std::string line =
      fmt::format("tpsc: frame {}{}  {:.1f} fps", frames_done_,
                  m_.frames ? fmt::format("/{}", *m_.frames) : "", frames_done_ / since_start);
  if (tty_) {
    std::fprintf(stderr, "\r%s   ", line.c_str());
    printed_progress_ = true;
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

// Parallel branches (`parallel: N`): within a frame, a frame-loop node waits for the loop nodes
// it reads over undelayed edges (what it reads from prefetched nodes is there before the frame
// starts; a delayed edge reads the previous frame). A Source in the loop may set the frame's
// stamp, which every node after it in execution order must see, or end the run: it waits for
// every loop node before it, and every loop node after it waits for it. When the loop's nodes
// form one chain anyway (each waits, directly or not, for the one before it), nothing could run
// beside anything: the frame runs one node after the other, with no thread to hand work to.
void Executor::plan_parallel() {
  for (int i : m_.order)
    if (!is_ahead_[i]) loop_nodes_.push_back(i);
  threads_ = m_.parallel.value_or(kDefaultParallel);
  if (threads_ <= 1 || loop_nodes_.size() < 2) {
    threads_ = 1;
    return;
  }
  const std::vector<std::set<int>> before = frame_dependencies();
  if (one_chain(before)) {
    threads_ = 1;
    return;
  }
  waiting_on_.assign(n_, {});
  waits_for_.assign(n_, 0);
  for (int i : loop_nodes_) {
    waits_for_[i] = static_cast<int>(before[i].size());
    for (int j : before[i]) waiting_on_[j].push_back(i);  // in execution order: ready in order
  }
}

// By frame-loop node, the loop nodes it waits for within a frame (see plan_parallel).
std::vector<std::set<int>> Executor::frame_dependencies() const {
  std::vector<std::set<int>> before(n_);
  for (const auto& c : m_.conns)
    if (!c.delay && !is_ahead_[c.from]) before[c.to].insert(c.from);
  for (std::size_t k = 0; k < loop_nodes_.size(); ++k) {
    const int i = loop_nodes_[k];
    if (m_.nodes[i].resolved->info->kind != sdk::ComponentKind::Source) continue;
    for (std::size_t e = 0; e < loop_nodes_.size(); ++e)
      if (e < k)
        before[i].insert(loop_nodes_[e]);
      else if (e > k)
        before[loop_nodes_[e]].insert(i);
  }
  return before;
}

// True when every loop node waits, directly or not, for the one before it in execution order.
bool Executor::one_chain(const std::vector<std::set<int>>& before) const {
  std::vector<std::vector<char>> anc(n_, std::vector<char>(n_, 0));
  for (int i : loop_nodes_)  // in execution order: every node one waits for comes before it
    for (int j : before[i]) {
      anc[i][j] = 1;
      for (std::size_t x = 0; x < n_; ++x) anc[i][x] = anc[i][x] || anc[j][x];
    }
  for (std::size_t k = 1; k < loop_nodes_.size(); ++k)
    if (!anc[loop_nodes_[k]][loop_nodes_[k - 1]]) return false;
  return true;
}

void Executor::start_branches(Branches& b) {
  for (int t = 1; t < threads_; ++t) b.workers.emplace_back([this, &b] { branch_worker(b); });
}

void Executor::branch_worker(Branches& b) {
  std::unique_lock<std::mutex> lock(b.mu);
  std::uint64_t seen = 0;
  while (true) {
    b.cv.wait(lock, [&] { return b.quit || b.generation != seen; });
    if (b.quit) return;
    seen = b.generation;
    work_on_frame(b, lock);
  }
}

// Runs ready nodes of the frame at hand until the frame is done. Called with b.mu held; it is
// released around process(), so that the other threads pick their nodes meanwhile. Each node
// works on a copy of the frame's stamp, merged back when it returns.
void Executor::work_on_frame(Branches& b, std::unique_lock<std::mutex>& lock) {
  while (!b.quit && !b.done()) {
    if (b.stopped || b.ready.empty()) {
      b.cv.wait(lock);
      continue;
    }
    const int i = b.ready.front();
    b.ready.pop_front();
    ++b.running;
    FrameStamp stamp = b.stamp;
    const int frame = b.frame;
    lock.unlock();
    Step st = Step::Ok;
    double ms = 0;
    std::exception_ptr error;
    try {
      st = run_node(i, frame, cur_[i], &cur_, ms, stamp);
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    --b.running;
    if (error)
      node_failed(b, i, error);
    else
      node_done(b, i, st, ms, stamp);
    b.cv.notify_all();
  }
}

// Of several nodes that fail on one frame, the one first in execution order is raised; under b.mu.
void Executor::node_failed(Branches& b, int i, std::exception_ptr error) {
  if (!b.error || rank_[i] < b.error_rank) {
    b.error = std::move(error);
    b.error_rank = rank_[i];
  }
  b.stopped = true;
}

// What one node's return means for the frame (as in run_frame_sequential); under b.mu.
void Executor::node_done(Branches& b, int i, Step st, double ms, const FrameStamp& after) {
  if (st == Step::Exhausted || st == Step::Idle) {
    b.step = st;
    b.stopped = true;
    return;
  }
  times_[i].add(ms);
  b.stamp.degraded = b.stamp.degraded || after.degraded;
  if (after.rank < b.stamp.rank) {
    b.stamp.value = after.value;
    b.stamp.rank = after.rank;
  }
  if (st == Step::Skip || !stamp_ok(b.stamp, b.frame, b.stamp_checked)) {
    b.skip = true;
    b.stopped = true;
    return;
  }
  --b.pending;
  for (int j : waiting_on_[i])
    if (--b.left[j] == 0) b.ready.push_back(j);
}

// The frame loop's nodes of one frame, spread over the branch threads (this one included).
// After a missed deadline or a failure no other node of the frame starts; those already running
// finish it (and their outputs are dropped with the frame). Of several failures, the one of the
// node first in execution order is raised.
Step Executor::run_frame_parallel(Branches& b, int frame, FrameStamp& stamp, bool& skip,
                                  bool& stamp_checked) {
  if (skip) return Step::Ok;
  std::unique_lock<std::mutex> lock(b.mu);
  b.frame = frame;
  b.left = waits_for_;
  b.ready.clear();
  for (int i : loop_nodes_)
    if (waits_for_[i] == 0) b.ready.push_back(i);
  b.pending = static_cast<int>(loop_nodes_.size());
  b.running = 0;
  b.stopped = b.skip = false;
  b.step = Step::Ok;
  b.stamp = stamp;
  b.stamp_checked = stamp_checked;
  b.error = nullptr;
  ++b.generation;
  b.cv.notify_all();
  work_on_frame(b, lock);
  if (b.error) std::rethrow_exception(b.error);
  stamp = b.stamp;
  skip = b.skip;
  stamp_checked = b.stamp_checked;
  return b.step;
}

// The frame loop's nodes of one frame, one after the other in execution order.
Step Executor::run_frame_sequential(int frame, FrameStamp& stamp, bool& skip, bool& stamp_checked) {
  Step st = Step::Ok;
  for (int i : loop_nodes_) {
    if (skip) break;
    double ms = 0;
    st = run_node(i, frame, cur_[i], &cur_, ms, stamp);
    if (st == Step::Exhausted || st == Step::Idle) break;
    times_[i].add(ms);
    skip = st == Step::Skip || !stamp_ok(stamp, frame, stamp_checked);
  }
  return st;
}

void Executor::frame_loop() {
  tty_ = opt_.progress && ::isatty(2);
  plan_prefetch();
  plan_parallel();
  Prefetcher pf;
  if (!ahead_.empty()) pf.thread = std::thread([&] { prefetch_thread(pf); });
  Branches br;
  start_branches(br);
  const auto t_loop = Clock::now();
  last_progress_ = t_loop;
  for (int frame = 0;; ++frame) {
    if (m_.frames && frame >= *m_.frames) break;
    if (opt_.stop && opt_.stop->load()) {
      if (!m_.live) throw RuntimeError(fmt::format("interrupted on frame {}", frame));
      stopped_by_signal_ = true;
      break;
    }
    bool skip = false, stamp_checked = false;
    Step st = Step::Ok;
    FrameStamp stamp;
    if (!ahead_.empty() && !take_prefetched(pf, frame, stamp, skip, stamp_checked)) break;
    st = threads_ > 1 ? run_frame_parallel(br, frame, stamp, skip, stamp_checked)
                      : run_frame_sequential(frame, stamp, skip, stamp_checked);
    if (st == Step::Exhausted) break;
    if (st == Step::Idle || skip) {  // live idle: the same frame index again
      if (st == Step::Idle)
        --frame;
      else  // nothing of the frame is kept; the delayed edges still hold the last frame's
        ++faults_.frames_skipped;
      for (auto& c : cur_) c.clear();
      continue;
    }
    end_frame(frame, stamp_checked, stamp);
    if (frames_done_ == 1) first_s_ = s_since(t_loop);
    print_progress(t_loop);
  }
  if (printed_progress_) std::fprintf(stderr, "\n");
  loop_s_ = s_since(t_loop);
}

// finish() on every exit path, for every component that was configured.
void Executor::finish_all() {
  std::string finish_error;
  for (const auto& c : created_) {
    sdk::Report& r = reports_[c.name];
    std::string msg;
    try {
      c.component->finish(r);
    } catch (const std::exception& e) {
      msg = one_line("component '" + c.name + "' failed in finish(): " + e.what());
    } catch (...) {
      msg = "component '" + c.name + "' failed in finish(): unknown exception";
    }
    if (msg.empty()) continue;
    if (failure_)
      spdlog::warn("{}", msg);
    else if (finish_error.empty())
      finish_error = msg;
  }
  if (!failure_ && !finish_error.empty()) {
    error_text_ = finish_error;
    failure_ = std::make_exception_ptr(RuntimeError(finish_error));
  }
}

nlohmann::json Executor::faults_json() {
  std::lock_guard<std::mutex> lock(faults_.mu);  // the prefetch thread is joined; for form
  nlohmann::json f;
  f["frames_skipped"] = faults_.frames_skipped;
  f["frames_degraded"] = faults_.frames_degraded;
  f["stamp_not_increasing"] = faults_.stamp_not_increasing;
  f["deadline_missed"] = nlohmann::json::object();
  f["nonfinite_estimates"] = nlohmann::json::object();
  std::string summary;
  auto add = [&](const std::string& s) { summary += (summary.empty() ? "" : ", ") + s; };
  for (int i : m_.order) {
    const std::string& name = m_.nodes[i].name;
    if (const int k = faults_.deadline_missed[i]) {
      f["deadline_missed"][name] = k;
      add(fmt::format("{} missed its deadline {}x", name, k));
    }
    if (const int k = faults_.nonfinite[i]) {
      f["nonfinite_estimates"][name] = k;
      add(fmt::format("{} output {} non-finite pose(s)", name, k));
    }
  }
  if (faults_.stamp_not_increasing)
    add(fmt::format("{} stamp(s) not increasing", faults_.stamp_not_increasing));
  if (!summary.empty())
    spdlog::warn("{} frame(s) skipped, {} degraded: {}", faults_.frames_skipped,
                 faults_.frames_degraded, summary);
  return f;
}

StageTiming stage_timing(const NodeDef& d, const sdk::StreamStats& v) {
  StageTiming st;
  st.node = d.name;
  st.type = d.spec.type;
  st.total_ms = v.total();
  st.max_ms = v.max();
  st.mean_ms = v.mean();
  st.median_ms = v.median();
  return st;
}

// metrics.json; fills result.frames, wall_s and stages on the way.
nlohmann::json Executor::metrics_json(RunResult& result) {
  result.frames = frames_done_;
  result.wall_s = loop_s_;
  nlohmann::json j;
  j["pipeline"] = m_.name;
  j["file"] = m_.path;
  j["seed"] = m_.seed;
  j["frames"] = frames_done_;
  j["wall_s"] = loop_s_;
  j["fps"] = loop_s_ > 0 ? frames_done_ / loop_s_ : 0.0;
  j["fps_after_first"] = steady_fps();  // frames 1..N-1: the steady tracking rate
  j["total_s"] = s_since(t_start_);
  j["status"] = failure_ ? "failed" : "ok";
  if (m_.live) {
    j["live"] = true;
    j["stopped"] = stopped_by_signal_ ? "signal" : "end";
  }
  j["prefetch"] = depth_used_;
  j["parallel"] = threads_;
  if (depth_used_ > 0) {
    j["prefetch_nodes"] = ahead_names_;
    j["prefetch_wait_ms"] = {{"median", waits_.median()}, {"mean", waits_.mean()}};
  }
  if (failure_) j["error"] = error_text_;
  j["faults"] = faults_json();
  j["stages"] = nlohmann::json::object();
  j["nodes"] = nlohmann::json::object();
  for (int i : m_.order) {
    const StageTiming st = stage_timing(m_.nodes[i], times_[i]);
    result.stages.push_back(st);
    auto& js = j["stages"][st.node];
    js = {{"type", st.type},           {"total_ms", st.total_ms}, {"mean_ms", st.mean_ms},
          {"median_ms", st.median_ms}, {"max_ms", st.max_ms},     {"calls", times_[i].count()}};
    if (deadline_[i] > 0) {
      js["deadline_ms"] = deadline_[i];
      js["deadline_missed"] = faults_.deadline_missed[i];
    }
    j["nodes"][st.node] = nlohmann::json::object();
  }
  for (const auto& c : created_)
    for (const auto& [key, raw] : reports_[c.name].entries()) {
      nlohmann::json value = nlohmann::json::parse(raw, nullptr, false);
      if (value.is_discarded()) value = raw;
      set_nested(j["nodes"], c.name + "." + key, std::move(value));
    }
  return j;
}

// Atomically (temp file + rename): a run killed while writing leaves no half JSON.
void Executor::write_metrics(const RunResult& result) {
  if (opt_.out_dir.empty()) return;
  const std::string file = (bfs::path(opt_.out_dir) / "metrics.json").string();
  try {
    write_file_atomic(file, result.metrics_json + "\n");
  } catch (const std::exception&) {
    if (!failure_) failure_ = std::current_exception();
  }
}

void Executor::print_table(const RunResult& result) const {
  std::string t = fmt::format("{:<20} {:<28} {:>10} {:>9} {:>9} {:>9}\n", "stage", "type",
                              "total ms", "mean ms", "median ms", "max ms");
  double sum_mean = 0;
  for (const auto& s : result.stages) {
    t += fmt::format("{:<20} {:<28} {:>10.2f} {:>9.3f} {:>9.3f} {:>9.3f}\n", s.node, s.type,
                     s.total_ms, s.mean_ms, s.median_ms, s.max_ms);
    sum_mean += s.mean_ms;
  }
  t += fmt::format("{:<20} {:<28} {:>10} {:>9.3f}\n", "all stages", "", "", sum_mean);
  if (depth_used_ > 0)
    t += fmt::format(
        "prefetch {}: {} ran ahead in a thread of their own; the frame loop waited {:.3f} "
        "ms/frame "
        "(median) for it\n",
        depth_used_, join(ahead_names_), waits_.median());
  if (threads_ > 1)
    t += fmt::format("parallel {}: the frame loop's independent nodes ran in {} threads\n",
                     threads_, threads_);
  t += fmt::format("{} frames in {:.3f} s: {:.1f} fps (throughput of the whole run)", frames_done_,
                   loop_s_, loop_s_ > 0 ? frames_done_ / loop_s_ : 0.0);
  if (frames_done_ > 1)
    t += fmt::format("; after frame 0 ({:.3f} s): {:.1f} fps", first_s_, steady_fps());
  t += "\n";
  for (const auto& c : created_)
    for (const auto& [key, raw] : reports_.at(c.name).entries()) {
      if (key != "summary") continue;
      const auto v = nlohmann::json::parse(raw, nullptr, false);
      if (v.is_string()) t += c.name + ": " + v.get<std::string>() + "\n";
    }
  std::fputs(t.c_str(), stdout);
  std::fflush(stdout);
}

RunResult Executor::run() {
  make_output_dir();
  try {
    instantiate_nodes();
    frame_loop();
  } catch (...) {
    failure_ = std::current_exception();
    try {
      throw;
    } catch (const std::exception& e) {
      error_text_ = e.what();
    } catch (...) {
      error_text_ = "unknown exception";
    }
  }
  finish_all();
  if (loop_s_ == 0) loop_s_ = s_since(t_start_);
  RunResult result;
  result.metrics_json = metrics_json(result).dump(2);
  write_metrics(result);
  if (!opt_.quiet) print_table(result);
  if (failure_) std::rethrow_exception(failure_);
  return result;
}

}  // namespace

RunResult run_pipeline(const PipelineDef& def) { return Executor(def).run(); }

}  // namespace tpsc::fw::detail
