// Runs one of the project's binaries as a user would, in a given working
// folder, and collects its exit status and output.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace capture::test {

struct Ran {
  int rc = -1;  ///< exit status; -1: not run or killed
  bool killed = false;  ///< still running after the time bound: killed (SIGKILL)
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// `args` (args[0]: the binary's path) with working folder `cwd`; stdout and
/// stderr go through files beside `cwd` (not into it: tests list its files).
/// With `max_seconds` > 0 a program still running after that long is killed
/// (the test stays bounded and fails instead of hanging).
inline Ran run_binary(const std::vector<std::string>& args, const std::filesystem::path& cwd, double max_seconds = 0) {
  const std::filesystem::path base = cwd.parent_path() / (".run_binary_" + std::to_string(getpid()));
  const std::string out_file = base.string() + ".out", err_file = base.string() + ".err";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, cwd.c_str());
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  Ran r;
  pid_t pid;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return r;
  int status = 0;
  if (max_seconds > 0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(max_seconds);
    bool done = false;
    while (!(done = waitpid(pid, &status, WNOHANG) == pid) && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (!done) {
      kill(pid, SIGKILL);
      r.killed = true;
    }
  }
  if (max_seconds <= 0 || r.killed) waitpid(pid, &status, 0);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out_file);
  r.err = slurp(err_file);
  std::filesystem::remove(out_file);
  std::filesystem::remove(err_file);
  return r;
}

/// Every file under `root` that a hostile `touch PWNED_x` would have made.
inline std::vector<std::string> pwned(const std::filesystem::path& root) {
  std::vector<std::string> found;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root))
    if (e.path().filename().string().rfind("PWNED", 0) == 0) found.push_back(e.path().string());
  return found;
}

}  // namespace capture::test
