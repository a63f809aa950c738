// The Python session layer (scripts/python/ratem_session.py) against
// the C++ one (net::Sessions, run by ratem-session-peer over real UDP on
// loopback), both ways, without a daemon: identities, the shared-key mode,
// replays, refusals, cookies, restarts, rotation, and the client's Sender and
// ResultReader in sessions. The Python half is tests/python/session_interop.py,
// one case per test, run by Debian's /usr/bin/python3 with python3-nacl.

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "harness.h"

namespace ratem::testing {
namespace {

constexpr char kPython[] = "/usr/bin/python3";

fs::path Pb2Dir() {
  return fs::path(RATEM_BINARY_DIR) / "proto" / "python";
}

bool PythonReady() {
  static const bool ready =
      std::system(
          (std::string(kPython) + " -c 'import google.protobuf, nacl.bindings' >/dev/null 2>&1")
              .c_str()) == 0 &&
      fs::exists(Pb2Dir() / "ratem_pb2.py");
  return ready;
}

// Runs one case of session_interop.py; its output is printed, and it fails
// the test when it exits non-zero or a check says FAILED.
void RunCase(const std::string& name) {
  if (!PythonReady())
    GTEST_SKIP() << kPython << " without python3-protobuf or python3-nacl, or no "
                 << (Pb2Dir() / "ratem_pb2.py").string();
  TempDir dir;
  const CommandResult py = RunCommand(
      {"env", "PYTHONPATH=" + (fs::path(RATEM_SOURCE_DIR) / "scripts" / "python").string(),
       "RATEM_PB2_DIR=" + Pb2Dir().string(), kPython,
       (fs::path(RATEM_SOURCE_DIR) / "tests/python/session_interop.py").string(),
       Binary("ratem-session-peer").string(), dir.path().string(), name},
      dir.path());
  std::printf("%s", py.out.c_str());
  EXPECT_EQ(py.code, 0) << py.out;
  EXPECT_EQ(py.out.find("FAILED"), std::string::npos) << py.out;
  EXPECT_NE(py.out.find("ok "), std::string::npos) << py.out;
}

TEST(PythonSessions, IdentityFilesReadAndWrittenAlikeAndRefusedWhenOpen) {
  RunCase("files");
}
TEST(PythonSessions, PythonInitiatorToCppResponder) {
  RunCase("py_to_cpp");
}
TEST(PythonSessions, CppInitiatorToPythonResponderWithAcks) {
  RunCase("cpp_to_py");
}
TEST(PythonSessions, ReplaysAreRefusedBeforeAndAfterThePythonResponderRestarts) {
  RunCase("replay");
}
TEST(PythonSessions, SharedKeyModeBothWays) {
  RunCase("shared_key");
}
TEST(PythonSessions, WrongKeysNamesRolesClocksAndBytesAreRefused) {
  RunCase("refused");
}
TEST(PythonSessions, CookiesUnderLoadBothWays) {
  RunCase("cookies");
}
TEST(PythonSessions, ARestartedResponderIsReachedAgainBothWays) {
  RunCase("restart");
}
TEST(PythonSessions, SessionsRotateBothWays) {
  RunCase("rekey");
}
TEST(PythonSessions, TheClientsSenderAndResultReaderInSessions) {
  RunCase("client");
}

}  // namespace
}  // namespace ratem::testing
