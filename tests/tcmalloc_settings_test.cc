// The allocator setting every model binary gets from mmst::tcmalloc (model/util/tcmalloc_settings.cc).
#include <gperftools/malloc_extension.h>
#include <gtest/gtest.h>

#include <cstdlib>

namespace {

TEST(TcmallocSettings, FreedMemoryStaysMappedUnlessTheEnvironmentSaysOtherwise) {
  const char* rate = std::getenv("TCMALLOC_RELEASE_RATE");
  if (rate == nullptr) {
    EXPECT_EQ(MallocExtension::instance()->GetMemoryReleaseRate(), 0.0);
  } else {
    EXPECT_EQ(MallocExtension::instance()->GetMemoryReleaseRate(), std::atof(rate));
  }
  // The process's malloc is tcmalloc's (the setting would be a no-op on glibc's).
  size_t allocated = 0;
  EXPECT_TRUE(MallocExtension::instance()->GetNumericProperty("generic.current_allocated_bytes", &allocated));
  EXPECT_GT(allocated, 0u);
}

}  // namespace
