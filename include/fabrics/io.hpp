/// \file
/// File input and output shared by the library and its tools: whole-file reads with errors that
/// name the file and the cause, and atomic writes.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include <fabrics/core/types.hpp>

namespace fabrics {

/// The whole content of \p path (binary). \p what names the file's role in the error, e.g. "config
/// file". \throws Error "cannot read <what> '<path>': <cause>" if it cannot be opened or read.
inline std::string read_file(const std::string& path, const std::string& what = "file") {
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + what + " '" + path + "': " + (errno ? std::strerror(errno) : "cannot open"));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error("cannot read " + what + " '" + path + "': read error");
  return ss.str();
}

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
