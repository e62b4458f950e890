// The checks run before LibTorch reads a checkpoint: zip directories and pickles built byte by
// byte here, so each expected refusal is known by hand.
#include "model/checkpoint/archive_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <string>
#include <vector>

namespace mmst::archive_check {
namespace {

using ::testing::HasSubstr;

std::string Le(uint64_t v, int bytes) {
  std::string s;
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  return s;
}

uint32_t Crc(const std::string& s) {
  return static_cast<uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(s.data()), static_cast<uInt>(s.size())));
}

std::string RawDeflate(const std::string& s) {
  z_stream z{};
  deflateInit2(&z, Z_BEST_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&z, s.size()), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(s.data()));
  z.avail_in = static_cast<uInt>(s.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// One entry of a hand-made zip; the overrides make it lie about itself.
struct Entry {
  std::string name, data;
  uint16_t method = 0;
  int64_t declared_size = -1;  // else the real size
  int64_t crc = -1;            // else the real CRC
};

std::string Zip(const std::vector<Entry>& entries) {
  std::string file, dir;
  for (const auto& e : entries) {
    const std::string stored = e.method == 8 ? RawDeflate(e.data) : e.data;
    const uint64_t size = e.declared_size >= 0 ? e.declared_size : e.data.size();
    const uint32_t crc = e.crc >= 0 ? static_cast<uint32_t>(e.crc) : Crc(e.data);
    const uint64_t offset = file.size();
    const std::string sizes = Le(crc, 4) + Le(stored.size(), 4) + Le(size, 4);
    file += Le(0x04034b50, 4) + Le(20, 2) + Le(0, 2) + Le(e.method, 2) + Le(0, 4) + sizes + Le(e.name.size(), 2) +
            Le(0, 2) + e.name + stored;
    dir += Le(0x02014b50, 4) + Le(20, 2) + Le(20, 2) + Le(0, 2) + Le(e.method, 2) + Le(0, 4) + sizes +
           Le(e.name.size(), 2) + Le(0, 2) + Le(0, 2) + Le(0, 2) + Le(0, 2) + Le(0, 4) + Le(offset, 4) + e.name;
  }
  const uint64_t dir_at = file.size();
  file += dir;
  file += Le(0x06054b50, 4) + Le(0, 2) + Le(0, 2) + Le(entries.size(), 2) + Le(entries.size(), 2) +
          Le(dir.size(), 4) + Le(dir_at, 4) + Le(0, 2);
  return file;
}

// The bytes of a string literal, NULs included.
template <size_t N>
std::string Bytes(const char (&s)[N]) {
  return std::string(s, N - 1);
}

// PROTO 2, EMPTY_LIST, BINPUT 0, STOP: the pickle of [].
const std::string kEmptyList = Bytes("\x80\x02]q\x00.");

TEST(ArchiveCheck, AcceptsStoredAndDeflatedEntriesWithTheirCrc) {
  const std::string code(5000, 'x');
  const std::string zip = Zip({{"m/data.pkl", kEmptyList}, {"m/code/a.py", code, 8}, {"m/data/0", "abcd"}});
  auto entries = ReadZipDirectory(zip);
  ASSERT_TRUE(entries.ok()) << entries.status();
  ASSERT_EQ(entries->size(), 3u);
  EXPECT_EQ((*entries)[1].name, "m/code/a.py");
  EXPECT_EQ((*entries)[1].method, 8);
  EXPECT_EQ((*entries)[1].size, 5000u);
  EXPECT_LT((*entries)[1].compressed_size, 100u);
  auto inflated = ExtractEntry(zip, (*entries)[1]);
  ASSERT_TRUE(inflated.ok()) << inflated.status();
  EXPECT_EQ(*inflated, code);
  EXPECT_TRUE(CheckArchive(zip).ok()) << CheckArchive(zip);
}

TEST(ArchiveCheck, RefusesDeclaredSizesTheFileCannotHold) {
  // A 4 GB deflated entry in a file of a few hundred bytes: LibTorch would allocate 4 GB first.
  const std::string zip = Zip({{"m/data.pkl", kEmptyList}, {"m/code/a.py", "tiny", 8, 0xfffffff0}});
  auto entries = ReadZipDirectory(zip);
  ASSERT_FALSE(entries.ok());
  EXPECT_EQ(entries.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(entries.status().message()),
              HasSubstr("zip entry 'm/code/a.py' declares 4294967280 bytes: more than a"));
  // The limit is on all entries together: 4 x the file + 1 MiB.
  const std::string many = Zip({{"a", "x", 8, 700000}, {"b", "y", 8, 700000}});
  auto refused = ReadZipDirectory(many);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("zip entry 'b' declares 700000 bytes"));
}

TEST(ArchiveCheck, RefusesStoredEntriesThatLieAboutTheirSize) {
  auto entries = ReadZipDirectory(Zip({{"m/data/0", "abcd", 0, 40}}));
  ASSERT_FALSE(entries.ok());
  EXPECT_THAT(std::string(entries.status().message()), HasSubstr("is stored with 4 bytes but declares 40"));
}

TEST(ArchiveCheck, RefusesDamagedBytesByCrc) {
  const std::string zip = Zip({{"m/data.pkl", kEmptyList}, {"m/data/0", "abcd", 0, -1, 12345}});
  auto s = CheckArchive(zip);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(std::string(s.message()), HasSubstr("zip entry 'm/data/0' fails its CRC-32 check"));
}

TEST(ArchiveCheck, RefusesWhatIsNotAZip) {
  auto s = ReadZipDirectory("not a zip archive at all, just text");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(std::string(s.status().message()), HasSubstr("no zip end-of-central-directory record"));
  const std::string zip = Zip({{"m/data.pkl", kEmptyList}});
  auto truncated = ReadZipDirectory(zip.substr(0, 10) + zip.substr(50));  // 40 bytes lost before the directory
  ASSERT_FALSE(truncated.ok());
  EXPECT_THAT(std::string(truncated.status().message()), HasSubstr("is outside the"));
  auto method = ReadZipDirectory(Zip({{"m/x", "abc", 12}}));
  ASSERT_FALSE(method.ok());
  EXPECT_THAT(std::string(method.status().message()), HasSubstr("compression method 12"));
}

std::string Message(const std::string& pickle) {
  auto s = CheckPickle(pickle);
  return s.ok() ? "OK" : std::string(s.message());
}

TEST(ArchiveCheck, PickleWalkAcceptsWhatLibTorchWrites) {
  EXPECT_EQ(Message(kEmptyList), "OK");
  // ((1, 'ab', {}), [(1, 'ab', {}), True]): MARK BININT1 1 BINUNICODE 'ab' EMPTY_DICT TUPLE BINPUT 0,
  // EMPTY_LIST BINPUT 1 MARK BINGET 0 NEWTRUE APPENDS, TUPLE2, STOP.
  const std::string p = Bytes("\x80\x02(K\x01X\x02\x00\x00\x00" "ab}tq\x00]q\x01(h\x00\x88" "e\x86.");
  EXPECT_EQ(Message(p), "OK");
}

TEST(ArchiveCheck, PickleWalkRefusesLengthsPastTheEnd) {
  // BINUNICODE declaring 0xfffffff0 bytes: LibTorch reserves and zero-fills that much before reading.
  EXPECT_EQ(Message(Bytes("\x80\x02X\xf0\xff\xff\xff" "ab.")),
            "pickle declares a string of 4294967280 bytes with 3 left (byte 2)");
  EXPECT_EQ(Message(Bytes("\x80\x02J\x01\x02")), "pickle ends inside an opcode's argument (byte 2)");
  EXPECT_EQ(Message(Bytes("\x80\x02]")), "pickle ends before STOP (byte 3)");
  EXPECT_EQ(Message(Bytes("\x80\x02" "c__torch__\nNoNewline")),
            "pickle has a GLOBAL name without its newline (byte 2)");
}

TEST(ArchiveCheck, PickleWalkRefusesMemoIndicesThatSkipAhead) {
  // LONG_BINPUT 100,000,000: LibTorch would grow its memo table to 1.6 GB of empty values.
  EXPECT_EQ(Message(Bytes("\x80\x02]r\x00\xe1\xf5\x05.")), "pickle puts memo slot 100000000 with only 0 set (byte 3)");
  EXPECT_EQ(Message(Bytes("\x80\x02h\x00.")), "pickle gets memo slot 0 with only 0 set (byte 2)");
  EXPECT_EQ(Message(Bytes("\x80\x02q\x00.")), "pickle pops more values than its stack holds (byte 2)");
}

TEST(ArchiveCheck, PickleWalkRefusesBrokenStructure) {
  EXPECT_EQ(Message(Bytes("\x80\x02]t.")), "pickle closes a container with no MARK (byte 3)");
  EXPECT_EQ(Message(Bytes("\x80\x02](e.")), "OK");
  EXPECT_EQ(Message(Bytes("\x80\x02(e.")), "pickle appends to a container that is not on the stack (byte 3)");
  EXPECT_EQ(Message(Bytes("\x80\x02(Nd.")), "pickle has a DICT with a key and no value (byte 4)");
  EXPECT_EQ(Message(Bytes("\x80\x02NN(\x86t.")), "pickle closes a container whose MARK was popped (byte 6)");
  EXPECT_EQ(Message(Bytes("\x80\x02NN.")), "pickle stops with 2 values on the stack, not 1 (byte 4)");
  EXPECT_EQ(Message(Bytes("\x80\x02NR.")), "pickle pops more values than its stack holds (byte 3)");
  EXPECT_EQ(Message(Bytes("\x80\x02V.")), "pickle has opcode 0x56, which LibTorch's unpickler does not read (byte 2)");
  EXPECT_EQ(Message(Bytes("\x80\x03N.")), "pickle is not pickle protocol 2 (byte 0)");
  EXPECT_EQ(Message(Bytes("\x80\x02\x8a\x04\x00\x00\x00\x00.")),
            "pickle has a LONG1 of 4 bytes (LibTorch reads only 8) (byte 2)");
}

TEST(ArchiveCheck, ArchiveNamesTheRecordWithTheBadPickle) {
  const std::string zip = Zip({{"m/data.pkl", kEmptyList}, {"m/constants.pkl", Bytes("\x80\x02h\x05.")}});
  auto s = CheckArchive(zip);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(std::string(s.message()), "record 'm/constants.pkl': pickle gets memo slot 5 with only 0 set (byte 2)");
}

}  // namespace
}  // namespace mmst::archive_check
