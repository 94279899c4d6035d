#include "pchekov/io.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "pchekov/error.h"

namespace pchekov {
namespace {

std::string Message(const std::string& text) {
  try {
    ParseVector(text, "--q");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ParseVector, AcceptsCommasAndSpaces) {
  const Eigen::VectorXd v = ParseVector(" 0.5, -1e-2 3\t4,,5 ", "--q");
  ASSERT_EQ(v.size(), 5);
  EXPECT_DOUBLE_EQ(v[0], 0.5);
  EXPECT_DOUBLE_EQ(v[1], -0.01);
  EXPECT_DOUBLE_EQ(v[4], 5);
}

TEST(ParseVector, RejectsBadTokensNamingThem) {
  EXPECT_EQ(Message(""), "--q: no values given");
  EXPECT_EQ(Message(" , "), "--q: no values given");
  EXPECT_EQ(Message("1,abc,3"), "--q: 'abc' is not a number");
  EXPECT_EQ(Message("1,2x"), "--q: '2x' is not a number");
  EXPECT_EQ(Message("nan"), "--q: 'nan' is not a finite number");
  EXPECT_EQ(Message("1,inf"), "--q: 'inf' is not a finite number");
  EXPECT_EQ(Message("1e999"), "--q: '1e999' is not a finite number");
}

TEST(WriteFileAtomic, WritesAndReplaces) {
  const std::string path = "/tmp/pchekov_io_test_" + std::to_string(::getpid());
  WriteFileAtomic(path, "first");
  WriteFileAtomic(path, "second");
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), "second");
  std::remove(path.c_str());
}

TEST(WriteFileAtomic, UnwritableFolderNamesThePath) {
  try {
    WriteFileAtomic("/nonexistent/dir/out.json", "x");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/out.json"), std::string::npos);
  }
}

}  // namespace
}  // namespace pchekov
