// Reference: the project version in CMakeLists.txt and `git rev-parse`.
#include "fieldsense/version.h"

#include <gtest/gtest.h>

#include <regex>

namespace fieldsense {
namespace {

TEST(Version, MatchesProjectVersion) { EXPECT_STREQ(version(), FIELDSENSE_EXPECTED_VERSION); }

TEST(Version, GitCommitIsHexOrUnknown) {
  const std::string c = git_commit();
  EXPECT_TRUE(std::regex_match(c, std::regex("([0-9a-f]{12}(-dirty)?)|unknown"))) << c;
}

TEST(Version, NamesTheLoadedNumericalLibraries) {
  const std::string d = dependency_versions();
  EXPECT_NE(d.find("CHOLMOD 3.0.14"), std::string::npos) << d;
  EXPECT_NE(d.find("SUNDIALS 6.4.1"), std::string::npos) << d;
  EXPECT_NE(d.find("Eigen 3.4"), std::string::npos) << d;
}

}  // namespace
}  // namespace fieldsense
