#include "datasets/scene_tracks.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "model/util/atomic_file.h"

namespace mmst::datasets {
namespace {

constexpr char kMagic[] = "mmst-scene-v1\n";
constexpr size_t kMagicSize = sizeof(kMagic) - 1;

template <class T>
void Put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

// Reads values off a byte buffer; `ok` turns false at the first read past its end.
struct Reader {
  const std::string& data;
  size_t at = 0;
  bool ok = true;
  template <class T>
  T Get() {
    T value{};
    if (!ok || data.size() - at < sizeof(T)) {
      ok = false;
      return value;
    }
    std::memcpy(&value, data.data() + at, sizeof(T));
    at += sizeof(T);
    return value;
  }
};

}  // namespace

SceneTracks SceneTracks::FromTracks(const std::vector<features::Track>& tracks) {
  SceneTracks s;
  std::map<double, std::vector<Entry>> by_time;
  for (size_t v = 0; v < tracks.size(); ++v) {
    s.ids_.push_back(tracks[v].agent_id);
    s.lengths_.push_back(tracks[v].length_m);
    s.widths_.push_back(tracks[v].width_m);
    for (const auto& p : tracks[v].points) by_time[p.time_s].push_back({static_cast<uint32_t>(v), p.pose});
  }
  for (auto& [time, entries] : by_time) {
    s.frames_.push_back({time, s.entries_.size(), s.entries_.size() + entries.size()});
    s.entries_.insert(s.entries_.end(), entries.begin(), entries.end());
  }
  return s;
}

absl::Status SceneTracks::Write(const std::string& path) const {
  std::string out(kMagic, kMagicSize);
  Put<uint32_t>(out, static_cast<uint32_t>(ids_.size()));
  for (size_t v = 0; v < ids_.size(); ++v) {
    Put<uint32_t>(out, static_cast<uint32_t>(ids_[v].size()));
    out += ids_[v];
    Put<double>(out, lengths_[v]);
    Put<double>(out, widths_[v]);
  }
  Put<uint32_t>(out, static_cast<uint32_t>(frames_.size()));
  for (const auto& f : frames_) {
    Put<double>(out, f.time_s);
    Put<uint32_t>(out, static_cast<uint32_t>(f.end - f.begin));
    for (size_t e = f.begin; e < f.end; ++e) {
      Put<uint32_t>(out, entries_[e].vehicle);
      Put<double>(out, entries_[e].pose.x);
      Put<double>(out, entries_[e].pose.y);
      Put<double>(out, entries_[e].pose.heading);
    }
  }
  return WriteFileAtomically(path, out);
}

absl::StatusOr<SceneTracks> SceneTracks::Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open scene tracks '", path, "'"));
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (data.compare(0, kMagicSize, kMagic) != 0)
    return absl::DataLossError(absl::StrCat(path, ": not an mmst-scene-v1 file"));
  Reader r{data, kMagicSize};
  SceneTracks s;
  const auto vehicles = r.Get<uint32_t>();
  for (uint32_t v = 0; r.ok && v < vehicles; ++v) {
    const auto size = r.Get<uint32_t>();
    if (!r.ok || data.size() - r.at < size) {
      return absl::DataLossError(absl::StrCat(path, ": vehicle ", v, ": truncated id"));
    }
    s.ids_.push_back(data.substr(r.at, size));
    r.at += size;
    const double length = r.Get<double>(), width = r.Get<double>();
    if (!r.ok) return absl::DataLossError(absl::StrCat(path, ": vehicle ", v, " ('", s.ids_.back(), "'): truncated"));
    if (!(length >= 0 && length < 100) || !(width >= 0 && width < 100)) {
      return absl::DataLossError(absl::StrCat(path, ": vehicle ", v, " ('", s.ids_.back(), "'): size ", length,
                                              " x ", width, " m is not in [0, 100)"));
    }
    s.lengths_.push_back(length);
    s.widths_.push_back(width);
  }
  const auto frames = r.Get<uint32_t>();
  if (!r.ok) return absl::DataLossError(absl::StrCat(path, ": truncated before the frames"));
  double previous = -INFINITY;
  for (uint32_t f = 0; f < frames; ++f) {
    const double time = r.Get<double>();
    const auto entries = r.Get<uint32_t>();
    if (!r.ok) return absl::DataLossError(absl::StrCat(path, ": frame ", f, ": truncated"));
    if (!std::isfinite(time) || !(time > previous)) {
      return absl::DataLossError(absl::StrCat(path, ": frame ", f, ": time ", time, " is not finite or not after the previous frame's"));
    }
    previous = time;
    Frame frame{time, s.entries_.size(), s.entries_.size()};
    for (uint32_t e = 0; e < entries; ++e) {
      Entry entry;
      entry.vehicle = r.Get<uint32_t>();
      entry.pose.x = r.Get<double>();
      entry.pose.y = r.Get<double>();
      entry.pose.heading = r.Get<double>();
      if (!r.ok) return absl::DataLossError(absl::StrCat(path, ": frame ", f, " entry ", e, ": truncated"));
      if (entry.vehicle >= vehicles || !std::isfinite(entry.pose.x) || !std::isfinite(entry.pose.y) ||
          !std::isfinite(entry.pose.heading)) {
        return absl::DataLossError(absl::StrCat(path, ": frame ", f, " entry ", e,
                                                ": no such vehicle or a non-finite pose"));
      }
      s.entries_.push_back(entry);
    }
    frame.end = s.entries_.size();
    s.frames_.push_back(frame);
  }
  if (r.at != data.size()) return absl::DataLossError(absl::StrCat(path, ": ", data.size() - r.at, " bytes after the last frame"));
  return s;
}

int SceneTracks::Find(const std::string& id) const {
  auto it = std::find(ids_.begin(), ids_.end(), id);
  return it == ids_.end() ? -1 : static_cast<int>(it - ids_.begin());
}

std::vector<features::Neighbor> SceneTracks::NeighborsOf(const std::vector<features::TrackPoint>& history, int agent,
                                                         const features::Bounds& area, double tolerance_s) const {
  std::vector<features::Neighbor> out;
  std::unordered_map<uint32_t, size_t> slot;
  for (const auto& h : history) {
    // The frames within tolerance of this step: frames are sorted by time.
    auto it = std::lower_bound(frames_.begin(), frames_.end(), h.time_s - tolerance_s,
                               [](const Frame& f, double t) { return f.time_s < t; });
    for (; it != frames_.end() && it->time_s <= h.time_s + tolerance_s; ++it) {
      for (size_t e = it->begin; e < it->end; ++e) {
        const Entry& entry = entries_[e];
        if (static_cast<int>(entry.vehicle) == agent) continue;
        const auto& p = entry.pose;
        if (p.x < area.min_x || p.x > area.max_x || p.y < area.min_y || p.y > area.max_y) continue;
        auto [at, added] = slot.emplace(entry.vehicle, out.size());
        if (added) {
          features::Neighbor n;
          n.id = ids_[entry.vehicle];
          if (lengths_[entry.vehicle] > 0) n.length_m = lengths_[entry.vehicle];
          if (widths_[entry.vehicle] > 0) n.width_m = widths_[entry.vehicle];
          out.push_back(std::move(n));
        }
        out[at->second].points.push_back({it->time_s, p});
      }
    }
  }
  return out;
}

}  // namespace mmst::datasets
