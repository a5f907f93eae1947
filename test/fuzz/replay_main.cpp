// Replays fuzz inputs without libFuzzer (any compiler): every file of the folders given on the
// command line goes through the target FABRICS_FUZZ_TARGET names, as the fuzzer would run it. ctest
// runs it on test/fuzz/corpus/<target> — the seeds and every input a fuzzing run found — so past
// findings stay fixed in every build.
#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv);
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  LLVMFuzzerInitialize(&argc, &argv);
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string path = argv[i];
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) {
      std::fprintf(stderr, "fuzz replay: no such file or folder '%s'\n", path.c_str());
      return 2;
    }
    if (!S_ISDIR(st.st_mode)) {
      files.push_back(path);
      continue;
    }
    DIR* d = ::opendir(path.c_str());
    while (dirent* e = d ? ::readdir(d) : nullptr)
      if (e->d_name[0] != '.') files.push_back(path + "/" + e->d_name);
    if (d) ::closedir(d);
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "fuzz replay: no inputs\n");
    return 2;
  }
  for (const std::string& f : files) {
    std::ifstream in(f, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string bytes = ss.str();
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("fuzz replay: %zu inputs, none crashed\n", files.size());
  return 0;
}
