#pragma once
// A model version from its checkpoint: read through the archive checks (and a size bound), its
// stages made (served_version.h), its pool of pinned workers started and warmed up. No torch in
// this header.

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/metrics.h"
#include "server/served_version.h"

namespace mmst::server {

/// Returns once every worker is warm and the version can answer. An empty `version` names it by
/// its checkpoint identity. Errors name the checkpoint's path and the cause.
absl::StatusOr<std::shared_ptr<ServedVersion>> LoadServedVersion(const std::string& name, const std::string& version,
                                                                 const std::string& checkpoint,
                                                                 const ServingOptions& options, ServiceMetrics* metrics);

}  // namespace mmst::server
