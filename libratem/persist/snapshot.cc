#include "persist/snapshot.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/enum_names.h"
#include "common/option_table.h"
#include "snapshot.pb.h"

namespace ratem::persist {
namespace {

constexpr std::string_view kMagic = "RATEMSNP";
constexpr std::size_t kHeaderSize = 8 + 4 + 8;
constexpr std::size_t kTrailerSize = 4;

// CRC-32 (IEEE 802.3, as gzip and PNG) of the payload: zlib's.
std::uint32_t Crc32(const std::uint8_t* data, std::size_t size) {
  uLong crc = ::crc32(0L, Z_NULL, 0);
  while (size > 0) {
    const auto n = static_cast<uInt>(std::min<std::size_t>(size, 1u << 30));
    crc = ::crc32(crc, data, n);
    data += n;
    size -= n;
  }
  return static_cast<std::uint32_t>(crc);
}

template <typename T>
void PutLittle(std::uint8_t* out, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i)
    out[i] = static_cast<std::uint8_t>(value >> (8 * i));
}

template <typename T>
T GetLittle(const std::uint8_t* in) {
  T value = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i)
    value |= static_cast<T>(static_cast<T>(in[i]) << (8 * i));
  return value;
}

std::string ErrnoText(int error) {
  return std::strerror(error);
}

void SetLine(DelayLine* to, const mapping::DelayLine& from) {
  to->set_delay(from.delay);
  to->set_sigma(from.sigma);
  to->set_rate(from.rate);
  to->set_weight(from.weight);
}

mapping::DelayLine GetLine(const DelayLine& from) {
  return mapping::DelayLine{from.delay(), from.sigma(), from.rate(), from.weight()};
}

// What an internal and a cross edge have in common: source, target, line, use.
template <typename To, typename From>
void SetEdge(To* to, const From& from) {
  to->set_source(from.source);
  to->set_target(from.target);
  SetLine(to->mutable_line(), from.line);
  to->set_used(from.used);
}

void SetPose(Pose2* to, const scan::Pose2& from) {
  to->set_x(from.x);
  to->set_y(from.y);
  to->set_theta(from.theta);
}

scan::Pose2 GetPose(const Pose2& from) {
  return scan::Pose2{from.x(), from.y(), from.theta()};
}

void SetPlaces(Places* to, const clustering::PlaceState& from) {
  for (const clustering::PlaceCellState& cell : from.cells) {
    PlaceCell* out = to->add_cells();
    out->set_id(cell.id);
    out->mutable_ranges()->Add(cell.ranges.begin(), cell.ranges.end());
    wire::ScanGeometry* g = out->mutable_geometry();
    g->set_first_angle_rad(cell.geometry.first_angle_rad);
    g->set_increment_rad(cell.geometry.increment_rad);
    g->set_max_range_m(cell.geometry.max_range_m);
    out->set_used(cell.used);
  }
  for (const clustering::PlaceEdgeState& edge : from.edges) {
    PlaceEdge* out = to->add_edges();
    out->set_from(edge.from);
    out->set_to(edge.to);
    out->set_weight(edge.weight);
    SetPose(out->mutable_relative(), edge.relative);
  }
  if (from.winner)
    to->set_winner(*from.winner);
  if (from.offset)
    SetPose(to->mutable_offset(), *from.offset);
  for (const clustering::CellId id : from.recent)
    to->add_recent(id);
  SetPose(to->mutable_step(), from.step);
  to->set_next_id(from.next_id);
  to->set_removed(from.removed);
  to->set_evicted(from.evicted);
  to->set_samples(from.samples);
  if (from.min_inliers)
    to->set_min_inliers(*from.min_inliers);
}

clustering::PlaceState GetPlaces(const Places& from) {
  clustering::PlaceState to;
  for (const PlaceCell& cell : from.cells()) {
    clustering::PlaceCellState& out = to.cells.emplace_back();
    out.id = cell.id();
    out.ranges.assign(cell.ranges().begin(), cell.ranges().end());
    out.geometry = scan::Geometry{cell.geometry().first_angle_rad(),
                                  cell.geometry().increment_rad(), cell.geometry().max_range_m()};
    out.used = cell.used();
  }
  for (const PlaceEdge& edge : from.edges())
    to.edges.push_back({edge.from(), edge.to(), edge.weight(), GetPose(edge.relative())});
  if (from.has_winner())
    to.winner = from.winner();
  if (from.has_offset())
    to.offset = GetPose(from.offset());
  to.recent.assign(from.recent().begin(), from.recent().end());
  to.step = GetPose(from.step());
  to.next_id = from.next_id();
  to.removed = from.removed();
  to.evicted = from.evicted();
  to.samples = from.samples();
  if (from.has_min_inliers())
    to.min_inliers = from.min_inliers();
  return to;
}

Snapshot ToProto(const SnapshotData& data, const Fingerprint& fingerprint) {
  Snapshot s;
  s.set_format_version(kSnapshotFormat);
  s.set_parameters_fingerprint(fingerprint.hash);
  for (const Parameter& p : fingerprint.parameters) {
    ParameterEntry* out = s.add_parameters();
    out->set_key(p.key);
    out->set_value(p.value);
    out->set_implied(p.implied);
  }
  s.set_modality(data.modality);
  s.set_saved_at_s(data.saved_at_s);
  Clustering* c = s.mutable_clustering();
  for (const clustering::CellState& cell : data.clustering.cells) {
    Cell* out = c->add_cells();
    out->set_id(cell.id);
    out->mutable_representative()->Add(cell.representative.data(),
                                       cell.representative.data() + cell.representative.size());
    out->set_alpha(cell.alpha);
    out->set_used(cell.used);
  }
  for (const clustering::EdgeState& edge : data.clustering.edges) {
    CellEdge* out = c->add_edges();
    out->set_from(edge.from);
    out->set_to(edge.to);
    out->set_weight(edge.weight);
  }
  if (data.clustering.winner)
    c->set_winner(*data.clustering.winner);
  c->set_next_id(data.clustering.next_id);
  c->set_removed(data.clustering.removed);
  c->set_evicted(data.clustering.evicted);
  c->set_samples(data.clustering.samples);
  if (data.clustering.precision)
    c->set_precision(*data.clustering.precision);
  if (data.clustering.places)
    SetPlaces(c->mutable_places(), *data.clustering.places);

  const mapping::MapState& state = data.map;
  TemporalMap* m = s.mutable_map();
  for (const mapping::MapState::ReceptorState& r : state.receptors) {
    Receptor* out = m->add_receptors();
    out->set_id(r.id);
    out->set_event(r.event);
    out->set_activity(r.activity);
    if (r.last)
      out->set_last(*r.last);
    out->set_warp(r.warp);
    out->set_used(r.used);
  }
  for (const mapping::InternalEdge& e : state.edges)
    SetEdge(m->add_edges(), e);
  for (const mapping::CrossEdge& e : state.cross_edges) {
    CrossEdge* out = m->add_cross_edges();
    out->set_modality(e.modality);
    SetEdge(out, e);
  }
  for (const mapping::MapState::ModalityState& modality : state.modalities) {
    Modality* out = m->add_modalities();
    out->set_name(modality.name);
    out->set_map_id(modality.map_id);
    out->set_absent(!modality.present);
    out->set_heard(modality.heard);
    for (const auto& r : modality.receptors) {
      RemoteReceptor* rr = out->add_receptors();
      rr->set_id(r.id);
      rr->set_activity(r.activity);
      rr->set_last(r.last);
    }
    if (modality.most_active) {
      RemoteReceptor* rr = out->mutable_most_active();
      rr->set_id(modality.most_active->id);
      rr->set_activity(modality.most_active->activity);
      rr->set_last(modality.most_active->last);
    }
  }
  if (state.winner)
    m->set_winner(*state.winner);
  if (state.last_created)
    m->set_last_created(*state.last_created);
  for (const mapping::ReceptorId r : state.previous_high)
    m->add_previous_high(r);
  if (state.last_event_time)
    m->set_last_event_time(*state.last_event_time);
  m->set_next_id(state.next_id);
  m->set_clock(state.clock);
  MapCounters* counters = m->mutable_counters();
  counters->set_receptors_removed(state.counters.receptors_removed);
  counters->set_edges_removed(state.counters.edges_removed);
  counters->set_evictions(state.counters.evictions);
  counters->set_merges(state.counters.merges);
  counters->set_consolidations(state.counters.consolidations);
  counters->set_modalities_removed(state.counters.modalities_removed);
  counters->set_splits(state.counters.splits);
  if (state.carried) {
    Prediction* p = m->mutable_carried();
    p->set_receptor(state.carried->receptor);
    p->set_event(state.carried->event);
    p->set_expected(state.carried->expected);
    p->set_score(state.carried->score);
    p->set_tolerance(state.carried->tolerance);
    p->set_support(state.carried->support);
    p->set_total(state.carried->total);
  }
  for (const mapping::ReceptorId r : state.orphans)
    m->add_orphans(r);
  for (const mapping::ReceptorId r : state.history)
    m->add_history(r);
  for (const mapping::CalibrationBin& b : state.calibration) {
    m->add_calibration_predictions(b.predictions);
    m->add_calibration_hits(b.hits);
  }
  s.set_map_id(data.map_id);
  return s;
}

SnapshotData FromProto(const Snapshot& s) {
  SnapshotData data;
  data.modality = s.modality();
  data.saved_at_s = s.saved_at_s();
  const Clustering& c = s.clustering();
  for (const Cell& cell : c.cells()) {
    clustering::CellState& out = data.clustering.cells.emplace_back();
    out.id = cell.id();
    out.representative =
        Eigen::Map<const Eigen::VectorXd>(cell.representative().data(), cell.representative_size());
    out.alpha = cell.alpha();
    out.used = cell.used();
  }
  for (const CellEdge& edge : c.edges())
    data.clustering.edges.push_back({edge.from(), edge.to(), edge.weight()});
  if (c.has_winner())
    data.clustering.winner = c.winner();
  data.clustering.next_id = c.next_id();
  data.clustering.removed = c.removed();
  data.clustering.evicted = c.evicted();
  data.clustering.samples = c.samples();
  if (c.has_precision())
    data.clustering.precision = c.precision();
  if (c.has_places())
    data.clustering.places = GetPlaces(c.places());

  const TemporalMap& m = s.map();
  mapping::MapState& state = data.map;
  // Format 1 names receptors by their index and knows no removals.
  const bool v1 = s.format_version() == 1;
  for (const Receptor& r : m.receptors()) {
    mapping::MapState::ReceptorState& out = state.receptors.emplace_back();
    out.id = v1 ? static_cast<mapping::ReceptorId>(state.receptors.size() - 1) : r.id();
    out.event = r.event();
    out.activity = r.activity();
    if (r.has_last())
      out.last = r.last();
    out.warp = r.warp();
    out.used = v1 ? 0 : r.used();
  }
  for (const InternalEdge& e : m.edges())
    state.edges.push_back({e.source(), e.target(), GetLine(e.line()), v1 ? 0 : e.used()});
  for (const CrossEdge& e : m.cross_edges()) {
    state.cross_edges.push_back(
        {e.modality(), e.source(), e.target(), GetLine(e.line()), v1 ? 0 : e.used()});
  }
  for (const Modality& modality : m.modalities()) {
    mapping::MapState::ModalityState& out = state.modalities.emplace_back();
    out.name = modality.name();
    out.map_id = modality.map_id();
    out.present = !modality.absent();
    out.heard = modality.heard();
    for (const RemoteReceptor& r : modality.receptors())
      out.receptors.push_back({r.id(), r.activity(), r.last()});
    if (modality.has_most_active()) {
      const RemoteReceptor& r = modality.most_active();
      out.most_active = mapping::MapState::RemoteReceptorState{r.id(), r.activity(), r.last()};
    }
  }
  if (m.has_winner())
    state.winner = m.winner();
  if (m.has_last_created())
    state.last_created = m.last_created();
  state.previous_high.assign(m.previous_high().begin(), m.previous_high().end());
  if (m.has_last_event_time())
    state.last_event_time = m.last_event_time();
  state.next_id = v1 ? static_cast<mapping::ReceptorId>(state.receptors.size()) : m.next_id();
  state.clock = m.clock();
  const MapCounters& counters = m.counters();
  state.counters.receptors_removed = counters.receptors_removed();
  state.counters.edges_removed = counters.edges_removed();
  state.counters.evictions = counters.evictions();
  state.counters.merges = counters.merges();
  state.counters.consolidations = counters.consolidations();
  state.counters.modalities_removed = counters.modalities_removed();
  state.counters.splits = counters.splits();
  if (m.has_carried()) {
    const Prediction& p = m.carried();
    state.carried =
        mapping::Prediction{p.receptor(), p.event(),     p.expected(),
                            p.score(),    p.tolerance(), mapping::PredictionSource::kCarried,
                            p.support(),  p.total()};
  }
  state.orphans.assign(m.orphans().begin(), m.orphans().end());
  state.history.assign(m.history().begin(), m.history().end());
  // ReadSnapshot refused counts that do not pair up.
  for (int b = 0; b < std::min(m.calibration_predictions_size(), m.calibration_hits_size()); ++b)
    state.calibration.push_back({m.calibration_predictions(b), m.calibration_hits(b)});
  data.map_id = s.map_id();
  return data;
}

// What the TemporalMap constructor does not check: times, remote receptors.
std::string CheckMapTimes(const mapping::MapState& state) {
  for (const mapping::MapState::ReceptorState& r : state.receptors) {
    if (r.last && !std::isfinite(*r.last))
      return "a receptor's last activation time is not finite";
  }
  if (state.last_event_time && !std::isfinite(*state.last_event_time))
    return "the last event time is not finite";
  for (const auto& modality : state.modalities) {
    std::unordered_set<mapping::ReceptorId> seen;
    for (const auto& r : modality.receptors) {
      if (!(r.activity >= 0.0 && r.activity <= 1.0) || !std::isfinite(r.last))
        return "remote receptor of modality '" + modality.name + "' out of range";
      if (!seen.insert(r.id).second)
        return "remote receptor listed twice in modality '" + modality.name + "'";
    }
  }
  return {};
}

// Receptor ids that the TemporalMap constructor accepts but a snapshot must
// not hold: in format 2, receptors without a next_id (the map would take one
// above its largest id, as for a state from before next_id, and could give
// out again the ids of receptors removed above it); in any format, a next_id
// that new receptors would overflow.
std::string CheckMapIds(const mapping::MapState& state, std::uint32_t format) {
  if (format >= 2 && state.next_id == 0 && !state.receptors.empty())
    return "receptors without a next_id";
  if (state.next_id > (std::uint64_t{1} << 63))
    return "next_id " + std::to_string(state.next_id) + " out of range";
  return {};
}

// Closes a file descriptor on scope exit.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0)
      ::close(fd_);
  }
  int get() const { return fd_; }
  // Closes now; returns 0 or the errno of close.
  int Close() {
    const int fd = fd_;
    fd_ = -1;
    return ::close(fd) == 0 ? 0 : errno;
  }

 private:
  int fd_;
};

// Writes all of `bytes`; returns 0 or the errno.
int WriteAll(int fd, const std::vector<std::uint8_t>& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR)
        continue;
      return errno;
    }
    done += static_cast<std::size_t>(n);
  }
  return 0;
}

std::string DirectoryOf(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

std::string UtcStamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  std::array<char, 32> buffer{};
  const std::size_t n = std::strftime(buffer.data(), buffer.size(), "%Y%m%dT%H%M%S", &tm);
  return std::string(buffer.data(), n);
}

// What follows "learned with other algorithm parameters" in the refusal of a
// snapshot whose fingerprint is `snapshot` under parameters whose fingerprint
// is `now` (their hashes differ): each parameter that differs, in `now`'s
// order, then those that only the snapshot lists; at most kMaxNamed.
std::string WhichDiffer(const Fingerprint& snapshot, const Fingerprint& now) {
  if (snapshot.parameters.empty()) {
    return " (the snapshot predates the list of parameters in snapshots, so which differ is not "
           "known)";
  }
  if (HashParameters(snapshot.parameters) != snapshot.hash)
    return " (the snapshot's list of parameters does not match its fingerprint)";
  // The first value of each key (a file may list one twice).
  std::unordered_map<std::string_view, std::string_view> then;
  for (const Parameter& p : snapshot.parameters)
    then.emplace(p.key, p.value);
  constexpr std::size_t kMaxNamed = 64;
  constexpr std::string_view kNotUsed = "not used";
  std::string text;
  std::size_t named = 0;
  const auto differ = [&](std::string_view key, std::string_view was, std::string_view is) {
    if (++named > kMaxNamed)
      return;
    text += text.empty() ? ": " : "; ";
    text.append(key).append(" ").append(was).append(" (snapshot) vs ").append(is).append(" (now)");
  };
  std::unordered_set<std::string_view> done;
  for (const Parameter& p : now.parameters) {
    if (!done.insert(p.key).second)
      continue;
    const auto was = then.find(p.key);
    if (was == then.end())
      differ(p.key, kNotUsed, p.value);
    else if (was->second != p.value)
      differ(p.key, was->second, p.value);
  }
  for (const Parameter& p : snapshot.parameters) {
    if (done.insert(p.key).second)
      differ(p.key, then.at(p.key), kNotUsed);
  }
  if (named > kMaxNamed)
    text += "; and " + std::to_string(named - kMaxNamed) + " more";
  if (text.empty())
    return " (the snapshot lists the same parameters, but its fingerprint differs)";
  return text;
}

}  // namespace

const char* SnapshotErrorKindName(SnapshotError::Kind kind) {
  using enum SnapshotError::Kind;
  static constexpr EnumName<SnapshotError::Kind> kNames[] = {
      {kNotFound, "not_found"}, {kUnreadable, "unreadable"},   {kCorrupt, "corrupt"},
      {kVersion, "version"},    {kFingerprint, "fingerprint"}, {kWrite, "write"}};
  return NameIn(kNames, kind);
}

std::uint64_t HashParameters(const std::vector<Parameter>& parameters) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  const auto add = [&hash](std::string_view text) {
    for (const char c : text) {
      hash ^= static_cast<unsigned char>(c);
      hash *= 0x100000001b3ull;
    }
  };
  for (const Parameter& p : parameters) {
    if (p.implied)
      continue;
    add(p.key);
    add("=");
    add(p.value);
    add("\n");
  }
  return hash;
}

Fingerprint ParametersFingerprint(const node::NodeOptions& options, std::uint32_t format) {
  // The keys, their order, and when each enters are the option tables'.
  std::vector<FingerprintLine> lines;
  FingerprintOf(clustering::ClusteringOptionTable(), options.clustering, format, lines);
  FingerprintOf(mapping::MappingOptionTable(), options.mapping, format, lines);
  FingerprintOf(mapping::FusionOptionTable(), options.fusion, format, lines);
  Fingerprint fingerprint;
  fingerprint.parameters.reserve(lines.size());
  for (FingerprintLine& line : lines)
    fingerprint.parameters.push_back(
        Parameter{std::move(line.key), std::move(line.value), line.implied});
  fingerprint.hash = HashParameters(fingerprint.parameters);
  return fingerprint;
}

void SaveSnapshot(const std::string& path, const SnapshotData& data,
                  const Fingerprint& fingerprint) {
  const auto fail = [&path](const std::string& what, int error) {
    throw SnapshotError(SnapshotError::Kind::kWrite,
                        "cannot save snapshot " + path + ": " + what +
                            (error != 0 ? ": " + ErrnoText(error) : std::string()));
  };
  std::string payload;
  if (!ToProto(data, fingerprint).SerializeToString(&payload))
    fail("cannot encode the state", 0);
  std::vector<std::uint8_t> bytes(kHeaderSize + payload.size() + kTrailerSize);
  std::memcpy(bytes.data(), kMagic.data(), kMagic.size());
  PutLittle<std::uint32_t>(bytes.data() + 8, kSnapshotFormat);
  PutLittle<std::uint64_t>(bytes.data() + 12, payload.size());
  std::memcpy(bytes.data() + kHeaderSize, payload.data(), payload.size());
  PutLittle<std::uint32_t>(bytes.data() + kHeaderSize + payload.size(),
                           Crc32(bytes.data() + kHeaderSize, payload.size()));

  const std::string temporary = path + ".tmp-" + std::to_string(::getpid());
  ::unlink(temporary.c_str());  // a leftover of an earlier process with this pid
  Fd fd(::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644));
  if (fd.get() < 0)
    fail("cannot create " + temporary, errno);
  const auto fail_removing = [&](const std::string& what, int error) {
    ::unlink(temporary.c_str());
    fail(what, error);
  };
  if (const int error = WriteAll(fd.get(), bytes); error != 0)
    fail_removing("cannot write " + temporary, error);
  if (::fsync(fd.get()) != 0)
    fail_removing("cannot fsync " + temporary, errno);
  if (const int error = fd.Close(); error != 0)
    fail_removing("cannot close " + temporary, error);
  if (::rename(temporary.c_str(), path.c_str()) != 0)
    fail_removing("cannot rename " + temporary, errno);

  const std::string directory = DirectoryOf(path);
  Fd dir(::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir.get() < 0)
    fail("cannot open directory " + directory, errno);
  // EINVAL: the file system does not sync directories.
  if (::fsync(dir.get()) != 0 && errno != EINVAL)
    fail("cannot fsync directory " + directory, errno);
}

std::vector<std::string> RemoveTemporaries(const std::string& path) {
  std::vector<std::string> removed;
  const std::string directory = DirectoryOf(path);
  const std::string base = std::filesystem::path(path).filename().string() + ".tmp-";
  DIR* dir = ::opendir(directory.c_str());
  if (dir == nullptr)
    return removed;
  while (const dirent* entry = ::readdir(dir)) {
    const std::string name = entry->d_name;
    if (name.size() <= base.size() || name.compare(0, base.size(), base) != 0)
      continue;
    if (name.find_first_not_of("0123456789", base.size()) != std::string::npos)
      continue;
    const std::string full = directory + "/" + name;
    if (::unlink(full.c_str()) == 0)
      removed.push_back(full);
  }
  ::closedir(dir);
  return removed;
}

SnapshotFile ReadSnapshot(const std::string& path) {
  using Kind = SnapshotError::Kind;
  const auto fail = [&path](Kind kind, const std::string& reason) {
    throw SnapshotError(kind, "snapshot " + path + ": " + reason);
  };
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) {
    const int error = errno;
    fail(error == ENOENT ? Kind::kNotFound : Kind::kUnreadable, ErrnoText(error));
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0)
    fail(Kind::kUnreadable, ErrnoText(errno));
  if (!S_ISREG(st.st_mode))
    fail(Kind::kUnreadable, "not a regular file");
  const auto file_size = static_cast<std::uint64_t>(st.st_size);
  if (file_size < kHeaderSize + kTrailerSize)
    fail(Kind::kCorrupt, "truncated (" + std::to_string(file_size) + " bytes)");
  if (file_size - kHeaderSize - kTrailerSize >
      static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
    fail(Kind::kCorrupt, "too large (" + std::to_string(file_size) + " bytes)");
  }
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(file_size));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::read(fd.get(), bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR)
      continue;
    if (n < 0)
      fail(Kind::kUnreadable, ErrnoText(errno));
    if (n == 0)
      fail(Kind::kCorrupt, "truncated while reading");
    done += static_cast<std::size_t>(n);
  }

  if (std::string_view(reinterpret_cast<const char*>(bytes.data()), kMagic.size()) != kMagic)
    fail(Kind::kCorrupt, "not a ratem snapshot (wrong magic)");
  const auto format = GetLittle<std::uint32_t>(bytes.data() + 8);
  if (format < 1 || format > kSnapshotFormat) {
    fail(Kind::kVersion, "file format " + std::to_string(format) + ", this build reads 1 to " +
                             std::to_string(kSnapshotFormat));
  }
  const auto length = GetLittle<std::uint64_t>(bytes.data() + 12);
  if (length != file_size - kHeaderSize - kTrailerSize) {
    fail(Kind::kCorrupt, "payload length " + std::to_string(length) +
                             " does not match the file size " + std::to_string(file_size) +
                             " (truncated?)");
  }
  const std::uint8_t* payload = bytes.data() + kHeaderSize;
  const auto stored_crc = GetLittle<std::uint32_t>(payload + length);
  if (Crc32(payload, length) != stored_crc)
    fail(Kind::kCorrupt, "checksum mismatch");
  Snapshot snapshot;
  if (!snapshot.ParseFromArray(payload, static_cast<int>(length)))
    fail(Kind::kCorrupt, "payload is not a Snapshot protobuf");
  if (snapshot.format_version() != format) {
    fail(Kind::kCorrupt, "payload format " + std::to_string(snapshot.format_version()) +
                             " differs from the header's");
  }
  SnapshotFile file;
  file.format = format;
  file.fingerprint.hash = snapshot.parameters_fingerprint();
  for (const ParameterEntry& p : snapshot.parameters())
    file.fingerprint.parameters.push_back(Parameter{p.key(), p.value(), p.implied()});
  if (const auto& m = snapshot.map();
      m.calibration_predictions_size() != m.calibration_hits_size()) {
    fail(Kind::kCorrupt,
         "inconsistent state: calibration has " + std::to_string(m.calibration_predictions_size()) +
             " prediction counts but " + std::to_string(m.calibration_hits_size()) + " hit counts");
  }
  file.data = FromProto(snapshot);
  if (const std::string problem = CheckMapTimes(file.data.map); !problem.empty())
    fail(Kind::kCorrupt, "inconsistent state: " + problem);
  if (const std::string problem = CheckMapIds(file.data.map, format); !problem.empty())
    fail(Kind::kCorrupt, "inconsistent state: " + problem);
  return file;
}

SnapshotData LoadSnapshot(const std::string& path, const node::NodeOptions& options) {
  node::Validate(options);
  using Kind = SnapshotError::Kind;
  const auto fail = [&path](Kind kind, const std::string& reason) {
    throw SnapshotError(kind, "snapshot " + path + ": " + reason);
  };
  SnapshotFile file = ReadSnapshot(path);
  if (const Fingerprint now = ParametersFingerprint(options, file.format);
      file.fingerprint.hash != now.hash) {
    fail(Kind::kFingerprint,
         "learned with other algorithm parameters" + WhichDiffer(file.fingerprint, now));
  }
  SnapshotData& data = file.data;
  if (data.modality != options.name) {
    fail(Kind::kFingerprint,
         "snapshot of modality '" + data.modality + "', expected '" + options.name + "'");
  }
  try {
    const node::ModalityNode restored(options, data.clustering, data.map, data.map_id);
  } catch (const std::exception& e) {
    fail(Kind::kCorrupt, std::string("inconsistent state: ") + e.what());
  }
  return data;
}

std::string SetAside(const std::string& path) {
  const std::string base = path + ".bad-" + UtcStamp();
  for (int n = 0; n < 1000; ++n) {
    const std::string candidate = n == 0 ? base : base + "-" + std::to_string(n);
    if (::renameat2(AT_FDCWD, path.c_str(), AT_FDCWD, candidate.c_str(), RENAME_NOREPLACE) == 0)
      return candidate;
    int error = errno;
    if (error == EINVAL || error == ENOSYS) {
      // The file system cannot rename without replacing: check, then rename.
      struct stat st {};
      if (::lstat(candidate.c_str(), &st) == 0)
        continue;
      if (::rename(path.c_str(), candidate.c_str()) == 0)
        return candidate;
      error = errno;
    }
    if (error == EEXIST)
      continue;
    throw SnapshotError(SnapshotError::Kind::kWrite,
                        "cannot set snapshot " + path + " aside: " + ErrnoText(error));
  }
  throw SnapshotError(SnapshotError::Kind::kWrite,
                      "cannot set snapshot " + path + " aside: every name " + base + "-N is taken");
}

}  // namespace ratem::persist
