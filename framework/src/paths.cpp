// Search paths, messages and other small helpers.
#include <fcntl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <boost/dll/runtime_symbol_info.hpp>
#include <boost/filesystem.hpp>
#include <cerrno>
#include <cstring>

#include "internal.h"

namespace tpsc::fw {

std::vector<std::string> default_data_path(const std::string& pipeline_dir) {
  std::vector<std::string> out;
  if (!pipeline_dir.empty()) out.push_back(pipeline_dir);
  for (auto& d : sdk::search_path_from_env("TPSC_DATA_PATH")) out.push_back(std::move(d));
  out.push_back(TPSC_SOURCE_DIR);
  try {
    const auto rel = boost::dll::program_location().parent_path() / TPSC_REL_DATA_DIR;
    if (boost::filesystem::is_directory(rel))
      out.push_back(boost::filesystem::weakly_canonical(rel).string());
  } catch (const std::exception&) {
  }
  out.push_back(TPSC_INSTALL_DATA_DIR);
  std::vector<std::string> unique;
  for (const auto& d : out)
    if (std::find(unique.begin(), unique.end(), d) == unique.end()) unique.push_back(d);
  return unique;
}

void write_file_atomic(const std::string& path, const std::string& text) {
  namespace bfs = boost::filesystem;
  const bfs::path target(path);
  const bfs::path tmp = target.parent_path() /
                        ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()));
  auto fail_with = [&](const std::string& why) {
    ::unlink(tmp.c_str());
    throw RuntimeError("cannot write " + path + ": " + why);
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw RuntimeError("cannot write " + path + ": " + std::strerror(errno));
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      fail_with(why);
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    fail_with(why);
  }
  if (::close(fd) != 0) fail_with(std::strerror(errno));
  if (::rename(tmp.c_str(), target.c_str()) != 0) fail_with(std::strerror(errno));
}

namespace detail {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  // Allowed distance grows with the word: none for 1-2 characters (anything would be "close").
  const std::size_t n = word.size();
  const std::size_t allowed = n <= 2 ? 0 : n <= 4 ? 1 : std::max<std::size_t>(2, n / 3);
  std::string best;
  std::size_t best_d = allowed + 1;
  for (const auto& c : candidates) {
    std::size_t d = edit_distance(word, c);
    // "voxel_grid" for "tpsc.preprocessor.voxel_grid": a missing namespace counts as close.
    if (c.size() > n && n > 0 && c.compare(c.size() - n, n, word) == 0 &&
        c[c.size() - n - 1] == '.')
      d = std::min<std::size_t>(d, 1);
    // "alpha" for "alpha_c": a prefix counts as close.
    if (n >= 3 && c.size() > n && c.compare(0, n, word) == 0) d = std::min<std::size_t>(d, 1);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string c = closest(word, candidates);
  return c.empty() ? std::string() : " (did you mean '" + c + "'?)";
}

std::string one_line(std::string s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\r') continue;
    if (s[i] == '\n') {
      while (!out.empty() && out.back() == ' ') out.pop_back();
      if (i + 1 < s.size()) out += "; ";
      continue;
    }
    out += s[i];
  }
  return out;
}

std::string Where::prefix() const {
  if (!override.empty()) return "--set '" + override + "': ";
  if (file.empty()) return line > 0 ? fmt::format("line {}:{}: ", line, col) : std::string();
  if (line <= 0) return file + ": ";
  return fmt::format("{}:{}:{}: ", file, line, col);
}

Where Where::of(const std::string& file, const YAML::Mark& m) {
  Where w;
  w.file = file;
  if (m.line >= 0) {
    w.line = m.line + 1;
    w.col = m.column + 1;
  }
  return w;
}

Where Where::of(const std::string& file, const YAML::Node& n) {
  if (!n.IsDefined()) return Where{file, 0, 0, {}};
  return of(file, n.Mark());
}

void fail(const Where& w, const std::string& message) {
  throw ConfigError(one_line(w.prefix() + message));
}

void install_logger(sdk::Config& config) {
  const std::string name = config.name;
  config.log = [name](sdk::LogLevel level, const std::string& msg) {
    const std::string text = "[" + name + "] " + one_line(msg);
    switch (level) {
      case sdk::LogLevel::Debug:
        spdlog::debug("{}", text);
        break;
      case sdk::LogLevel::Info:
        spdlog::info("{}", text);
        break;
      case sdk::LogLevel::Warn:
        spdlog::warn("{}", text);
        break;
      case sdk::LogLevel::Error:
        spdlog::error("{}", text);
        break;
    }
  };
}

}  // namespace detail
}  // namespace tpsc::fw
