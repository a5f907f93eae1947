/// \file
/// File output shared by the library and its tools: every file is written atomically.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include <unistd.h>

#include <fabrics/core/types.hpp>

namespace fabrics {

/// Writes \p bytes to \p path atomically: a temporary file beside it (named after the process id),
/// flushed and synced, then renamed over \p path. A failed write removes the temporary file and
/// leaves a previous \p path as it was. \throws Error naming the file and the cause.
inline void write_file_atomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(path + ": cannot write (cannot create '" + tmp + "': " + std::strerror(errno) + ")");
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() && std::fflush(f) == 0 &&
                  ::fsync(::fileno(f)) == 0;
  const int err = ok ? 0 : errno;
  if (std::fclose(f) != 0 || !ok) {
    const std::string why = std::strerror(ok ? errno : err);
    std::remove(tmp.c_str());
    throw Error(path + ": writing '" + tmp + "' failed (" + why + "); the previous file is untouched");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw Error(path + ": rename failed: " + why);
  }
}

}  // namespace fabrics
