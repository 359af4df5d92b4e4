// index.tsv and what each row's release means (unit, rest frame, translation channels).
#include <algorithm>

#include "model/data/asf_amc.h"
#include "model/data/bvh.h"
#include "model/data/dataset.h"
#include "model/data/error.h"
#include "model/data/text_scan.h"

namespace motion {
namespace {

std::vector<std::string_view> split_tabs(std::string_view line) {
  std::vector<std::string_view> out;
  size_t b = 0;
  for (;;) {
    const size_t e = line.find('\t', b);
    out.push_back(line.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b));
    if (e == std::string_view::npos) return out;
    b = e + 1;
  }
}

// "walk, elderly style" -> elderly: the last comma-separated part, when it is "NAME style".
std::string style_of(std::string_view description) {
  const size_t comma = description.rfind(',');
  if (comma == std::string_view::npos) return "";
  const std::string_view last = trim(description.substr(comma + 1));
  constexpr std::string_view suffix = " style";
  if (last.size() <= suffix.size() || last.substr(last.size() - suffix.size()) != suffix) return "";
  return std::string(last.substr(0, last.size() - suffix.size()));
}

}  // namespace

std::vector<IndexRow> read_index(const std::string& index_path) {
  const std::string text = read_file(index_path);
  check_text(text, index_path);
  Lines lines(text, index_path);
  std::string_view line;
  lines.next_nonblank(line);
  static const char* wanted[] = {"trial", "release", "file", "skeleton", "frames", "label", "description"};
  const auto header = split_tabs(line);
  int col[7];
  for (int w = 0; w < 7; ++w) {
    auto it = std::find(header.begin(), header.end(), wanted[w]);
    if (it == header.end()) lines.fail(std::string("header has no '") + wanted[w] + "' column");
    col[w] = static_cast<int>(it - header.begin());
  }
  std::vector<IndexRow> rows;
  while (lines.next(line)) {
    if (trim(line).empty()) continue;
    const auto f = split_tabs(line);
    if (f.size() != header.size())
      lines.fail("row has " + std::to_string(f.size()) + " fields, the header " + std::to_string(header.size()));
    IndexRow r;
    r.trial = f[col[0]];
    r.release = f[col[1]];
    r.file = f[col[2]];
    r.skeleton = f[col[3]];
    r.label = f[col[5]];
    r.description = f[col[6]];
    r.style = style_of(r.description);
    auto frames = parse_int(f[col[4]]);
    if (!frames || *frames < 0 || *frames > 100'000'000) lines.fail("bad frame count '" + std::string(f[col[4]]) + "'");
    r.frames = static_cast<int>(*frames);
    if (r.trial.empty() || r.file.empty()) lines.fail("empty trial or file field");
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string subject_of(const std::string& trial) { return trial.substr(0, trial.find('_')); }

double release_unit_metres(const std::string& release) {
  if (release == "mb" || release == "other" || release == "asfamc") return 0.0254 / 0.45;
  if (release == "daz" || release == "bandai") return 0.01;
  throw NotFound("unknown release '" + release + "' (known: mb, daz, other, asfamc, bandai)");
}

std::string release_of_path(const std::string& path) {
  if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".amc") == 0) return "asfamc";
  for (const char* r : {"mb", "daz", "other", "asfamc", "bandai"}) {
    const std::string dir = std::string("/") + r + "/";
    if (path.find(dir) != std::string::npos || path.compare(0, dir.size() - 1, dir.substr(1)) == 0) return r;
  }
  return "";
}

bool has_rest_frame(const std::string& release) { return release == "mb" || release == "daz"; }

bool has_translation_channels(const std::string& release) { return release == "bandai"; }

Motion read_release_bvh(const std::string& path, const std::string& release) {
  const Motion m = read_bvh(path, release.empty() ? 0.01 : release_unit_metres(release));
  return has_translation_channels(release) ? fold_translation_channels(m, path) : m;
}

Motion read_trial(const std::string& data_root, const IndexRow& row, bool drop_rest_frame) {
  const std::string path = data_root + "/" + row.file;
  Motion m = row.skeleton.empty() ? read_release_bvh(path, row.release)
                                  : read_asf_amc(data_root + "/" + row.skeleton, path);
  if (drop_rest_frame && has_rest_frame(row.release)) {
    if (m.frames < 2) throw ParseError(path + ": has no frame after the rest frame");
    const size_t c = m.skeleton.channel_count();
    m.values.erase(m.values.begin(), m.values.begin() + static_cast<std::ptrdiff_t>(c));
    --m.frames;
    // Two mb files follow the rest frame with all-zero frames (07_12: 1, 09_10: 4), the body at
    // the origin: a 2 m teleport that dominated the temporal loss. Drop those too.
    auto all_zero = [&](int f) {
      return std::all_of(m.frame(f), m.frame(f) + c, [](double v) { return v == 0.0; });
    };
    int zeros = 0;
    while (zeros + 1 < m.frames && all_zero(zeros)) ++zeros;
    m.values.erase(m.values.begin(), m.values.begin() + static_cast<std::ptrdiff_t>(c * zeros));
    m.frames -= zeros;
  }
  return m;
}

}  // namespace motion
