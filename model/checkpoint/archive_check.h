#pragma once
// Bounds checks for a LibTorch archive before LibTorch reads it. LibTorch trusts the sizes written
// inside an archive: a zip entry's declared size is allocated before its bytes are read, a pickled
// string's length is reserved (and zero-filled) before the string is read, and a memo index makes
// the unpickler grow its memo table to that index. A corrupt 51 KB file could so ask for gigabytes
// and a container's memory limit would kill the process instead of the loader reporting the bad
// file. These checks read the zip directory and walk every pickle in the archive, without
// building anything, and refuse any size the file cannot back. Plain C++ (no torch), so the
// torch-free test suite runs them under the sanitizers.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace mmst::archive_check {

/// One entry of a zip central directory, as an unzipper would read it.
struct ZipEntry {
  std::string name;
  uint16_t method = 0;             ///< 0 stored, 8 deflated
  uint32_t crc32 = 0;              ///< of the extracted bytes
  uint64_t compressed_size = 0;    ///< bytes in the file
  uint64_t size = 0;               ///< declared bytes after extraction
  uint64_t local_header_offset = 0;
  uint64_t data_offset = 0;        ///< where the entry's bytes start (after its local header)
};

/// The declared sizes of all entries together may exceed the file by this factor (plus
/// kDeclaredSlackBytes): LibTorch stores weights and pickles uncompressed and deflates only its
/// code records, which compress far less than this.
inline constexpr uint64_t kMaxExpansion = 4;
inline constexpr uint64_t kDeclaredSlackBytes = uint64_t{1} << 20;

/// Reads the central directory (zip64 records included) of the archive held in `file`. Refuses a
/// directory that does not fit in the file, an entry whose data lies outside the file, a method
/// other than stored or deflate, a stored entry whose two sizes differ, and declared sizes beyond
/// the bounds above.
absl::StatusOr<std::vector<ZipEntry>> ReadZipDirectory(std::string_view file);

/// The bytes of one entry after extraction (stored, or inflated up to its declared size), checked
/// against the entry's CRC-32.
absl::StatusOr<std::string> ExtractEntry(std::string_view file, const ZipEntry& entry);

/// Walks a pickle the way LibTorch's unpickler (protocol 2, the opcodes it implements) would,
/// tracking only the stack depth, the marks and the memo size. Refuses: a length past the end of
/// the pickle, a memo index that skips ahead of the memo table or reads an unset slot, an opcode
/// that pops more than the stack holds or needs a mark that is not there, an opcode LibTorch does
/// not read, and a pickle that ends before STOP or stops with other than one value. Messages give
/// the byte offset.
absl::Status CheckPickle(std::string_view pickle);

/// ReadZipDirectory, the CRC-32 of every entry (LibTorch's unzipper does not check them, so a
/// damaged file would otherwise load with wrong weights), and CheckPickle on every entry whose name
/// ends in ".pkl".
absl::Status CheckArchive(std::string_view file);

/// The bytes of the file at `path`, after CheckArchive passed on them; errors name the file
/// (DATA_LOSS for a corrupt archive, NOT_FOUND when it cannot be read). Load these bytes rather
/// than the file again, so that what was checked is what is read.
absl::StatusOr<std::string> ReadCheckedArchive(const std::string& path);

}  // namespace mmst::archive_check
