// tpsc corpus build SPEC --out DIR [--only REGEX] [--list] [--format F] [--data DIR]
// Builds the real sequences of a robustness corpus spec (tests/corpus/*.yaml, docs/robustness.md)
// into DIR/<entry name>/, skipping entries already built from the same options.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <regex>
#include <stdexcept>
#include <string>

#include "common.h"
#include "tpsc/sequence/corpus.h"

namespace {
namespace fs = std::filesystem;

struct CorpusArgs {
  std::string spec, out, only, data, format;
  bool list = false;
};

std::uintmax_t dir_bytes(const fs::path& d) {
  std::uintmax_t n = 0;
  std::error_code ec;
  for (const auto& f : fs::recursive_directory_iterator(d, ec))
    if (f.is_regular_file()) n += f.file_size();
  return n;
}

int build_all(const CorpusArgs& a) {
  tpsc::seq::CorpusSpec spec;
  std::string err;
  if (!tpsc::seq::load_corpus_spec(a.spec, a.data, spec, err)) throw std::invalid_argument(err);
  std::regex only;
  if (!a.only.empty()) {
    try {
      only = std::regex(a.only);
    } catch (const std::regex_error& e) {
      throw std::invalid_argument("--only '" + a.only + "': " + e.what());
    }
  }
  if (!a.format.empty())
    for (auto& e : spec.entries) e.build.format = a.format;
  std::vector<const tpsc::seq::CorpusEntry*> chosen;
  for (const auto& e : spec.entries)
    if (a.only.empty() || std::regex_search(e.name, only)) chosen.push_back(&e);
  if (a.list) {
    for (const auto* e : chosen) {
      if (e->kind == "real")
        std::printf("%-36s %-8s %-5s %-10s real %s label %u, %d frames at %g Hz, %g mm %g deg\n",
                    e->name.c_str(), e->split.c_str(), e->speed.c_str(), e->variant.c_str(),
                    e->scene.c_str(), e->label, e->build.frames, e->build.rate_hz,
                    e->build.speed_mm, e->build.speed_deg);
      else
        std::printf("%-36s %-8s %-5s %-10s synthetic %s, speed %g\n", e->name.c_str(),
                    e->split.c_str(), e->speed.c_str(), e->variant.c_str(), e->object.c_str(),
                    e->synthetic_speed);
    }
    std::printf("%zu entries\n", chosen.size());
    return tpsc::cli::kOk;
  }
  if (a.out.empty()) throw std::invalid_argument("corpus build: --out DIR is required");
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) throw std::runtime_error(a.out + ": cannot create: " + ec.message());
  int built = 0, skipped = 0, synthetic = 0;
  long frames = 0;
  double seconds = 0;
  std::uintmax_t bytes = 0;
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    const auto& e = *chosen[i];
    const std::string tag =
        "[" + std::to_string(i + 1) + "/" + std::to_string(chosen.size()) + "] " + e.name;
    if (e.kind != "real") {
      ++synthetic;
      std::fprintf(stderr, "%s: synthetic (%s, speed %g): nothing to build\n", tag.c_str(),
                   e.object.c_str(), e.synthetic_speed);
      continue;
    }
    const fs::path dir = fs::path(a.out) / e.name;
    if (tpsc::seq::corpus_entry_built(e, dir.string())) {
      ++skipped;
      std::fprintf(stderr, "%s: already built\n", tag.c_str());
      continue;
    }
    // Built into a side directory and renamed at the end: a directory under its own name is
    // complete.
    const fs::path partial = fs::path(a.out) / (e.name + ".partial");
    fs::remove_all(partial, ec);
    const auto t0 = std::chrono::steady_clock::now();
    if (!tpsc::seq::build_corpus_entry(e, partial.string(), err)) {
      fs::remove_all(partial, ec);
      throw std::runtime_error(err);
    }
    fs::remove_all(dir, ec);
    fs::rename(partial, dir, ec);
    if (ec) throw std::runtime_error(e.name + ": " + dir.string() + ": " + ec.message());
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    tpsc::seq::SequenceEvents ev;
    if (!tpsc::seq::read_events(dir.string(), ev, err)) throw std::runtime_error(err);
    const std::uintmax_t b = dir_bytes(dir);
    ++built;
    frames += ev.frames - static_cast<long>(ev.drops.size());
    seconds += s;
    bytes += b;
    std::fprintf(stderr, "%s: %d frames in %.1f s, %.0f MB (%s, %s, %s; %.1f mm %.1f deg/frame)\n",
                 tag.c_str(), ev.frames - static_cast<int>(ev.drops.size()), s, b / 1e6,
                 e.split.c_str(), e.speed.c_str(), e.variant.c_str(), ev.mean_mm, ev.mean_deg);
  }
  std::fprintf(stderr,
               "corpus %s: built %d (%ld frames, %.1f GB, %.0f s), already built %d, synthetic "
               "%d\n",
               spec.name.c_str(), built, frames, bytes / 1e9, seconds, skipped, synthetic);
  return tpsc::cli::kOk;
}

tpsc::cli::CommandRegistrar reg("corpus", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<CorpusArgs>();
  auto* corpus = app.add_subcommand("corpus", "The robustness corpus (docs/robustness.md)");
  corpus->require_subcommand(1);
  auto* sub =
      corpus->add_subcommand("build", "Build the real sequences of a corpus spec into DIR/<name>/");
  sub->add_option("spec", a->spec, "Corpus spec (e.g. tests/corpus/robustness.yaml)")->required();
  sub->add_option("--out,-o", a->out, "Output directory (one folder per entry)");
  sub->add_option("--only", a->only, "Only the entries whose name matches this regex");
  sub->add_flag("--list", a->list, "List the entries (split, speed, variant) and build nothing");
  sub->add_option("--format", a->format,
                  "Frame encoding of every entry, instead of the spec's (binary_compressed: ~3x "
                  "smaller, slower to read)")
      ->check(CLI::IsMember({"binary", "binary_compressed"}));
  sub->add_option("--data", a->data,
                  "Real data directory (default: the spec's data_dir, else tests/data/real)");
  sub->callback([a, &rc] { tpsc::cli::guarded(rc, [&] { return build_all(*a); }); });
});

}  // namespace
