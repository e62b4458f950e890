// SHA-256 against the standard's test vectors (FIPS 180-2, appendix B).
#include <gtest/gtest.h>

#include <string>

#include "model/util/digest.h"

namespace mmst {
namespace {

TEST(Digest, Sha256MatchesTheStandardsVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  const std::string zeros(3, '\0');  // bytes, not a C string: the zeros count
  EXPECT_EQ(Sha256Hex(zeros), "709e80c88487a2411e1ee4dfb9f22a861492d20c4765150c0c794abd70f8147c");
}

}  // namespace
}  // namespace mmst
