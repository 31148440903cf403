#include "tests/testing/program.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <filesystem>
#include <optional>

namespace taxirl::testutil {

ProgramResult RunProgram(const std::vector<std::string>& argv,
                         const std::vector<std::string>& extra_env, std::chrono::seconds deadline) {
  ProgramResult result;
  if (argv.empty()) {
    ADD_FAILURE() << "RunProgram needs at least the program's path";
    return result;
  }
  std::string folder_pattern =
      (std::filesystem::temp_directory_path() / "taxirl-program-XXXXXX").string();
  if (mkdtemp(folder_pattern.data()) == nullptr) {
    ADD_FAILURE() << "cannot make a folder for the output of " << argv[0];
    return result;
  }
  const std::filesystem::path folder = folder_pattern;
  {
    BackgroundProcess child(argv, ChildStdio::Files(folder / "out", folder / "err"),
                            CleanEnvironment(extra_env));
    if (!child.started()) {
      ADD_FAILURE() << child.exec_error();
    } else if (const std::optional<int> status = child.Wait(deadline); !status) {
      ADD_FAILURE() << argv[0] << " did not finish within " << deadline.count()
                    << " s and was killed";
      child.Signal(SIGKILL);
      child.Wait(std::chrono::seconds(30));
    } else if (WIFEXITED(*status)) {
      result.exit_code = WEXITSTATUS(*status);
    }
    result.out = child.Stdout();
    result.err = child.Stderr();
  }
  std::error_code ignored;
  std::filesystem::remove_all(folder, ignored);
  return result;
}

}  // namespace taxirl::testutil
