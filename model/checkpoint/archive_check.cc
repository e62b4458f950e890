#include "model/checkpoint/archive_check.h"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace mmst::archive_check {
namespace {

// ---- zip (PKWARE APPNOTE 4.3) ----

constexpr uint32_t kEndOfCentralDirectory = 0x06054b50;
constexpr uint32_t kZip64Locator = 0x07064b50;
constexpr uint32_t kZip64EndOfCentralDirectory = 0x06064b50;
constexpr uint32_t kCentralHeader = 0x02014b50;
constexpr uint32_t kLocalHeader = 0x04034b50;
constexpr size_t kEndSize = 22, kLocatorSize = 20, kZip64EndSize = 56, kCentralSize = 46, kLocalSize = 30;
constexpr size_t kMaxComment = 0xffff;

// Little-endian reads; the caller has checked the range.
uint64_t Le(std::string_view s, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}

bool Fits(uint64_t offset, uint64_t length, uint64_t size) { return offset <= size && length <= size - offset; }

absl::Status Corrupt(const std::string& what) { return absl::DataLossError(what); }

// The end-of-central-directory record, searched backwards as unzippers do.
std::optional<size_t> FindEnd(std::string_view file) {
  if (file.size() < kEndSize) return std::nullopt;
  const size_t last = file.size() - kEndSize;
  const size_t first = last > kMaxComment ? last - kMaxComment : 0;
  for (size_t at = last + 1; at-- > first;) {
    if (Le(file, at, 4) == kEndOfCentralDirectory) return at;
  }
  return std::nullopt;
}

// Replaces the 0xffffffff fields of a central header by the zip64 extra field's values.
absl::Status ApplyZip64Extra(std::string_view extra, ZipEntry& e, bool need_size, bool need_compressed,
                             bool need_offset) {
  size_t at = 0;
  while (at + 4 <= extra.size()) {
    const uint64_t id = Le(extra, at, 2), length = Le(extra, at + 2, 2);
    if (!Fits(at + 4, length, extra.size())) return Corrupt("an extra field runs past its header");
    if (id == 0x0001) {
      size_t p = at + 4;
      const size_t end = p + length;
      auto take = [&](uint64_t& field) {
        if (p + 8 > end) return false;
        field = Le(extra, p, 8);
        p += 8;
        return true;
      };
      if ((need_size && !take(e.size)) || (need_compressed && !take(e.compressed_size)) ||
          (need_offset && !take(e.local_header_offset))) {
        return Corrupt("a zip64 extra field is too short for the sizes it replaces");
      }
      return absl::OkStatus();
    }
    at += 4 + length;
  }
  if (need_size || need_compressed || need_offset) return Corrupt("an entry needs a zip64 extra field it lacks");
  return absl::OkStatus();
}

// ---- pickle (LibTorch's unpickler, protocol 2) ----

enum Op : unsigned char {
  kMark = '(', kStop = '.', kBinInt = 'J', kBinInt1 = 'K', kBinInt2 = 'M', kNone = 'N', kBinPersId = 'Q',
  kReduce = 'R', kBinUnicode = 'X', kBuild = 'b', kGlobal = 'c', kDict = 'd', kEmptyDict = '}', kAppends = 'e',
  kBinGet = 'h', kLongBinGet = 'j', kList = 'l', kEmptyList = ']', kBinPut = 'q', kLongBinPut = 'r', kTuple = 't',
  kEmptyTuple = ')', kSetItems = 'u', kBinFloat = 'G', kProto = 0x80, kNewObj = 0x81, kTuple1 = 0x85,
  kTuple2 = 0x86, kTuple3 = 0x87, kNewTrue = 0x88, kNewFalse = 0x89, kLong1 = 0x8a,
};

class PickleWalker {
 public:
  explicit PickleWalker(std::string_view p) : p_(p) {}

  absl::Status Walk() {
    unsigned char op = 0;
    if (!Byte(op) || op != kProto) return Fail("does not start with PROTO");
    unsigned char protocol = 0;
    if (!Byte(protocol) || protocol != 2) return Fail("is not pickle protocol 2");
    while (true) {
      op_at_ = at_;
      if (!Byte(op)) return Fail("ends before STOP");
      if (auto s = Step(op); !s.ok()) return s;
      if (op == kStop) {
        if (depth_ != 1) return Fail(absl::StrCat("stops with ", depth_, " values on the stack, not 1"));
        return absl::OkStatus();
      }
    }
  }

 private:
  absl::Status Step(unsigned char op) {
    uint64_t n = 0;
    switch (op) {
      case kEmptyList: case kEmptyTuple: case kEmptyDict: case kNewTrue: case kNewFalse: case kNone:
        return Push();
      case kBinInt1: return Skip(1) ? Push() : Truncated();
      case kBinInt2: return Skip(2) ? Push() : Truncated();
      case kBinInt: return Skip(4) ? Push() : Truncated();
      case kBinFloat: return Skip(8) ? Push() : Truncated();
      case kLong1:
        if (!Read(1, n)) return Truncated();
        if (n != 8) return Fail(absl::StrCat("has a LONG1 of ", n, " bytes (LibTorch reads only 8)"));
        return Skip(8) ? Push() : Truncated();
      case kBinUnicode:
        if (!Read(4, n)) return Truncated();
        if (n > p_.size() - at_) {
          return Fail(absl::StrCat("declares a string of ", n, " bytes with ", p_.size() - at_, " left"));
        }
        at_ += n;
        return Push();
      case kGlobal:
        for (int i = 0; i < 2; ++i) {
          const size_t newline = p_.find('\n', at_);
          if (newline == std::string_view::npos) return Fail("has a GLOBAL name without its newline");
          at_ = newline + 1;
        }
        return Push();
      case kMark:
        marks_.push_back(depth_);
        return absl::OkStatus();
      case kTuple: case kList: case kDict: {
        size_t mark = 0;
        if (auto s = PopMark(mark); !s.ok()) return s;
        if (op == kDict && (depth_ - mark) % 2) return Fail("has a DICT with a key and no value");
        depth_ = mark + 1;
        return absl::OkStatus();
      }
      case kAppends: case kSetItems: {
        size_t mark = 0;
        if (auto s = PopMark(mark); !s.ok()) return s;
        if (mark == 0) return Fail("appends to a container that is not on the stack");
        if (op == kSetItems && (depth_ - mark) % 2) return Fail("has a SETITEMS with a key and no value");
        depth_ = mark;
        return absl::OkStatus();
      }
      case kTuple1: case kTuple2: case kTuple3: {
        const size_t k = op - kTuple1 + 1;
        if (depth_ < k) return Underflow();
        depth_ -= k - 1;
        return absl::OkStatus();
      }
      case kBinPut: case kLongBinPut:
        if (!Read(op == kBinPut ? 1 : 4, n)) return Truncated();
        if (depth_ == 0) return Underflow();
        // LibTorch's pickler numbers memo slots in order; a gap would make the unpickler fill it
        // (a 4-byte index is up to 4 G slots of 16 bytes).
        if (n > memo_) return Fail(absl::StrCat("puts memo slot ", n, " with only ", memo_, " set"));
        if (n == memo_) ++memo_;
        return absl::OkStatus();
      case kBinGet: case kLongBinGet:
        if (!Read(op == kBinGet ? 1 : 4, n)) return Truncated();
        if (n >= memo_) return Fail(absl::StrCat("gets memo slot ", n, " with only ", memo_, " set"));
        return Push();
      case kNewObj: case kBinPersId:
        if (depth_ == 0) return Underflow();
        if (op == kNewObj) --depth_;
        return absl::OkStatus();
      case kBuild: case kReduce:
        if (depth_ < 2) return Underflow();
        --depth_;
        return absl::OkStatus();
      case kStop:
        return absl::OkStatus();
      default:
        return Fail(absl::StrCat("has opcode 0x", absl::Hex(op), ", which LibTorch's unpickler does not read"));
    }
  }

  bool Byte(unsigned char& b) {
    if (at_ >= p_.size()) return false;
    b = static_cast<unsigned char>(p_[at_++]);
    return true;
  }
  bool Skip(size_t k) {
    if (k > p_.size() - at_) return false;
    at_ += k;
    return true;
  }
  bool Read(int bytes, uint64_t& v) {
    if (static_cast<size_t>(bytes) > p_.size() - at_) return false;
    v = Le(p_, at_, bytes);
    at_ += bytes;
    return true;
  }
  absl::Status Push() {
    ++depth_;
    return absl::OkStatus();
  }
  absl::Status PopMark(size_t& mark) {
    if (marks_.empty()) return Fail("closes a container with no MARK");
    mark = marks_.back();
    marks_.pop_back();
    if (mark > depth_) return Fail("closes a container whose MARK was popped");
    return absl::OkStatus();
  }
  absl::Status Fail(const std::string& why) const {
    return Corrupt(absl::StrCat("pickle ", why, " (byte ", op_at_, ")"));
  }
  absl::Status Truncated() const { return Fail("ends inside an opcode's argument"); }
  absl::Status Underflow() const { return Fail("pops more values than its stack holds"); }

  std::string_view p_;
  size_t at_ = 0, op_at_ = 0, depth_ = 0, memo_ = 0;
  std::vector<size_t> marks_;
};

}  // namespace

absl::StatusOr<std::vector<ZipEntry>> ReadZipDirectory(std::string_view file) {
  const uint64_t size = file.size();
  const auto end = FindEnd(file);
  if (!end) return Corrupt("no zip end-of-central-directory record (not a zip archive, or truncated)");
  uint64_t entries = Le(file, *end + 10, 2), dir_size = Le(file, *end + 12, 4), dir_offset = Le(file, *end + 16, 4);
  if (*end >= kLocatorSize && Le(file, *end - kLocatorSize, 4) == kZip64Locator) {
    const uint64_t at = Le(file, *end - kLocatorSize + 8, 8);
    if (!Fits(at, kZip64EndSize, size) || Le(file, at, 4) != kZip64EndOfCentralDirectory) {
      return Corrupt("the zip64 end-of-central-directory record is outside the file");
    }
    entries = Le(file, at + 32, 8);
    dir_size = Le(file, at + 40, 8);
    dir_offset = Le(file, at + 48, 8);
  }
  if (!Fits(dir_offset, dir_size, size)) {
    return Corrupt(absl::StrCat("the zip directory (", dir_size, " bytes at ", dir_offset, ") is outside the ",
                                size, "-byte file"));
  }
  if (entries > dir_size / kCentralSize) {
    return Corrupt(absl::StrCat("the zip directory declares ", entries, " entries in ", dir_size, " bytes"));
  }
  const uint64_t budget = kMaxExpansion * size + kDeclaredSlackBytes;
  uint64_t declared = 0;
  std::vector<ZipEntry> out;
  uint64_t at = dir_offset;
  const uint64_t dir_end = dir_offset + dir_size;
  for (uint64_t i = 0; i < entries; ++i) {
    if (!Fits(at, kCentralSize, dir_end) || Le(file, at, 4) != kCentralHeader) {
      return Corrupt(absl::StrCat("zip directory entry ", i, " is missing or corrupt"));
    }
    ZipEntry e;
    e.method = static_cast<uint16_t>(Le(file, at + 10, 2));
    e.crc32 = static_cast<uint32_t>(Le(file, at + 16, 4));
    e.compressed_size = Le(file, at + 20, 4);
    e.size = Le(file, at + 24, 4);
    const uint64_t name_len = Le(file, at + 28, 2), extra_len = Le(file, at + 30, 2), comment_len = Le(file, at + 32, 2);
    e.local_header_offset = Le(file, at + 42, 4);
    if (!Fits(at + kCentralSize, name_len + extra_len + comment_len, dir_end)) {
      return Corrupt(absl::StrCat("zip directory entry ", i, " runs past the directory"));
    }
    e.name = std::string(file.substr(at + kCentralSize, name_len));
    constexpr uint64_t kFull = 0xffffffff;
    if (auto s = ApplyZip64Extra(file.substr(at + kCentralSize + name_len, extra_len), e, e.size == kFull,
                                 e.compressed_size == kFull, e.local_header_offset == kFull);
        !s.ok()) {
      return Corrupt(absl::StrCat("zip entry '", e.name, "': ", s.message()));
    }
    at += kCentralSize + name_len + extra_len + comment_len;

    const std::string name = absl::StrCat("zip entry '", e.name, "'");
    if (e.method != 0 && e.method != 8) {
      return Corrupt(absl::StrCat(name, " uses compression method ", e.method, " (only stored and deflate)"));
    }
    if (e.method == 0 && e.compressed_size != e.size) {
      return Corrupt(absl::StrCat(name, " is stored with ", e.compressed_size, " bytes but declares ", e.size));
    }
    if (!Fits(e.local_header_offset, kLocalSize, size) || Le(file, e.local_header_offset, 4) != kLocalHeader) {
      return Corrupt(absl::StrCat(name, " has no local header at ", e.local_header_offset));
    }
    e.data_offset = e.local_header_offset + kLocalSize + Le(file, e.local_header_offset + 26, 2) +
                    Le(file, e.local_header_offset + 28, 2);
    if (!Fits(e.data_offset, e.compressed_size, size)) {
      return Corrupt(absl::StrCat(name, " has ", e.compressed_size, " bytes at ", e.data_offset, ", past the end of the ",
                                  size, "-byte file"));
    }
    if (e.size > budget - declared) {
      return Corrupt(absl::StrCat(name, " declares ", e.size, " bytes: more than a ", size,
                                  "-byte file can hold (limit ", budget, " bytes for all entries)"));
    }
    declared += e.size;
    out.push_back(std::move(e));
  }
  return out;
}

namespace {
// ReadZipDirectory checked the data's range.
std::string_view EntryData(std::string_view file, const ZipEntry& e) { return file.substr(e.data_offset, e.compressed_size); }

// zlib's crc32 takes a uInt length: feed it in pieces.
uint32_t Crc32(std::string_view bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (!bytes.empty()) {
    const size_t piece = std::min<size_t>(bytes.size(), 1u << 30);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(piece));
    bytes.remove_prefix(piece);
  }
  return static_cast<uint32_t>(crc);
}

absl::Status CheckCrc(std::string_view bytes, const ZipEntry& e) {
  if (Crc32(bytes) == e.crc32) return absl::OkStatus();
  return Corrupt(absl::StrCat("zip entry '", e.name, "' fails its CRC-32 check (the file is damaged)"));
}
}  // namespace

absl::StatusOr<std::string> ExtractEntry(std::string_view file, const ZipEntry& e) {
  const std::string_view data = EntryData(file, e);
  std::string out;
  if (e.method == 0) {
    out = std::string(data);
  } else {
    if (e.size > std::numeric_limits<uInt>::max() || e.compressed_size > std::numeric_limits<uInt>::max()) {
      return Corrupt(absl::StrCat("zip entry '", e.name, "' is too large to inflate in one pass"));
    }
    out.assign(e.size, '\0');
    z_stream z{};
    if (inflateInit2(&z, -MAX_WBITS) != Z_OK) return absl::InternalError("zlib inflateInit2 failed");
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
    z.avail_in = static_cast<uInt>(data.size());
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = static_cast<uInt>(out.size());
    const int rc = inflate(&z, Z_FINISH);
    const uint64_t produced = z.total_out;
    inflateEnd(&z);
    if (rc != Z_STREAM_END || produced != e.size) {
      return Corrupt(absl::StrCat("zip entry '", e.name, "' does not inflate to its declared ", e.size, " bytes"));
    }
  }
  if (auto s = CheckCrc(out, e); !s.ok()) return s;
  return out;
}

absl::Status CheckPickle(std::string_view pickle) { return PickleWalker(pickle).Walk(); }

absl::Status CheckArchive(std::string_view file) {
  auto entries = ReadZipDirectory(file);
  if (!entries.ok()) return entries.status();
  for (const auto& e : *entries) {
    if (!absl::EndsWith(e.name, ".pkl")) {
      // LibTorch's bundled unzipper skips CRC checks: without this a damaged weight would load.
      if (e.method == 0) {
        if (auto s = CheckCrc(EntryData(file, e), e); !s.ok()) return s;
      } else if (auto bytes = ExtractEntry(file, e); !bytes.ok()) {
        return bytes.status();
      }
      continue;
    }
    auto bytes = ExtractEntry(file, e);
    if (!bytes.ok()) return bytes.status();
    if (auto s = CheckPickle(*bytes); !s.ok()) return Corrupt(absl::StrCat("record '", e.name, "': ", s.message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadCheckedArchive(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read '", path, "'"));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return absl::NotFoundError(absl::StrCat("error reading '", path, "'"));
  if (auto s = CheckArchive(bytes); !s.ok()) {
    return absl::DataLossError(absl::StrCat("'", path, "' is not a sound archive: ", s.message()));
  }
  return bytes;
}

}  // namespace mmst::archive_check
