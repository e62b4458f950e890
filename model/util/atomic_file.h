#pragma once
// Atomic file replacement, shared by checkpoints, dataset manifests and training logs: write to a
// temporary file beside the target, fsync it, rename it over the target, fsync the folder. A crash
// never leaves a half-written file under the final name. Plain C++.

#include <functional>
#include <string>

#include "absl/status/status.h"

namespace mmst {

/// `write` fills the temporary file whose path it is given; on any failure the temporary is
/// removed and `path` is untouched.
absl::Status ReplaceFileAtomically(const std::string& path,
                                   const std::function<absl::Status(const std::string& temp_path)>& write);

/// The same for a text (or any byte string).
absl::Status WriteFileAtomically(const std::string& path, const std::string& contents);

/// Removes temporary files a killed writer left next to `path` (PATH.tmp.PID, and those of the
/// files PATH.* written alongside it, e.g. PATH.state.tmp.PID). Returns how many were removed.
int RemoveStaleTemporaries(const std::string& path);

}  // namespace mmst
