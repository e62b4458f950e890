#include "model/util/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"

namespace mmst {
namespace {

absl::Status FsyncPath(const std::string& path, bool directory) {
  const int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return absl::InternalError(absl::StrCat("cannot open '", path, "' to sync it"));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return absl::InternalError(absl::StrCat("fsync of '", path, "' failed"));
  return absl::OkStatus();
}

}  // namespace

absl::Status ReplaceFileAtomically(const std::string& path,
                                   const std::function<absl::Status(const std::string& temp_path)>& write) {
  namespace fs = std::filesystem;
  const fs::path final_path(path);
  const fs::path folder = final_path.has_parent_path() ? final_path.parent_path() : fs::path(".");
  const std::string temp =
      (folder / (final_path.filename().string() + ".tmp." + std::to_string(::getpid()))).string();
  auto fail = [&](absl::Status s) {
    std::remove(temp.c_str());
    return s;
  };
  if (auto s = write(temp); !s.ok()) return fail(s);
  if (auto s = FsyncPath(temp, false); !s.ok()) return fail(s);
  std::error_code ec;
  fs::rename(temp, final_path, ec);
  if (ec) return fail(absl::InternalError(absl::StrCat("renaming '", temp, "' to '", path, "': ", ec.message())));
  return FsyncPath(folder.string(), true);
}

int RemoveStaleTemporaries(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path final_path(path);
  const fs::path folder = final_path.has_parent_path() ? final_path.parent_path() : fs::path(".");
  const std::string prefix = final_path.filename().string();
  int removed = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name.find(".tmp.") != std::string::npos && entry.is_regular_file(ec)) {
      if (fs::remove(entry.path(), ec)) ++removed;
    }
  }
  return removed;
}

absl::Status WriteFileAtomically(const std::string& path, const std::string& contents) {
  return ReplaceFileAtomically(path, [&](const std::string& temp) {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out << contents;
    out.flush();
    if (!out) return absl::InternalError(absl::StrCat("cannot write '", temp, "' (disk full?)"));
    return absl::OkStatus();
  });
}

}  // namespace mmst
