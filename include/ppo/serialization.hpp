/// \file
/// The safetensors format (https://github.com/huggingface/safetensors): an 8-byte little-endian
/// header length N, N bytes of JSON {"name": {"dtype", "shape", "data_offsets": [begin, end]}, ...,
/// "__metadata__": {string: string}}, then the raw little-endian tensor bytes, offsets relative to the
/// end of the header. Files written here read in Python with `safetensors.torch.load_file`.
///
/// Reading validates everything before anything is used: header length within the file, JSON
/// syntax, known dtypes, shapes whose byte size matches the offsets, offsets inside the data and
/// covering it without holes or overlaps, no duplicate names. Writing is atomic (temporary file in
/// the same folder, then rename): a failed write leaves the previous file intact.
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <unistd.h>

#include <ppo/error.hpp>

namespace ppo {
namespace internal {

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE-754 float and double required");
inline bool little_endian() {
  const std::uint16_t x = 1;
  unsigned char c;
  std::memcpy(&c, &x, 1);
  return c == 1;
}

/// A JSON value, enough for safetensors headers and small configuration files.
struct Json {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject } type = Type::kNull;
  bool boolean = false;
  double number = 0;
  std::string text;  ///< String value, or the number's literal (exact integers).
  std::vector<Json> items;
  std::vector<std::pair<std::string, Json>> members;
  /// Member \p key or null.
  const Json* find(const std::string& key) const {
    for (const auto& m : members)
      if (m.first == key) return &m.second;
    return nullptr;
  }
};

/// Recursive-descent JSON parser; errors name \p what and the byte position.
class JsonParser {
 public:
  JsonParser(const std::string& s, std::string what) : s_(s), what_(std::move(what)) {}
  Json parse() {
    Json v = value(0);
    ws();
    if (i_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw Error(what_ + ": malformed JSON at byte " + std::to_string(i_) + ": " + why);
  }
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool eat(char c) {
    ws();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  Json value(int depth) {
    if (depth > 64) fail("nesting deeper than 64");
    ws();
    if (i_ >= s_.size()) fail("unexpected end");
    Json v;
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      v.type = Json::Type::kObject;
      if (eat('}')) return v;
      do {
        ws();
        if (i_ >= s_.size() || s_[i_] != '"') fail("expected a member name");
        std::string key = string();
        if (!eat(':')) fail("expected ':'");
        for (const auto& m : v.members)
          if (m.first == key) fail("duplicate member '" + key + "'");
        v.members.emplace_back(std::move(key), value(depth + 1));
      } while (eat(','));
      if (!eat('}')) fail("expected '}'");
    } else if (c == '[') {
      ++i_;
      v.type = Json::Type::kArray;
      if (eat(']')) return v;
      do v.items.push_back(value(depth + 1));
      while (eat(','));
      if (!eat(']')) fail("expected ']'");
    } else if (c == '"') {
      v.type = Json::Type::kString;
      v.text = string();
    } else if (s_.compare(i_, 4, "true") == 0) {
      v.type = Json::Type::kBool, v.boolean = true, i_ += 4;
    } else if (s_.compare(i_, 5, "false") == 0) {
      v.type = Json::Type::kBool, i_ += 5;
    } else if (s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      const std::size_t b = i_;
      if (s_[i_] == '-') ++i_;
      while (i_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[i_])) || s_[i_] == '.' ||
                                s_[i_] == 'e' || s_[i_] == 'E' || s_[i_] == '+' || s_[i_] == '-'))
        ++i_;
      v.type = Json::Type::kNumber;
      v.text = s_.substr(b, i_ - b);
      char* end = nullptr;
      v.number = std::strtod(v.text.c_str(), &end);
      if (end != v.text.c_str() + v.text.size()) fail("bad number '" + v.text + "'");
    } else {
      fail(std::string("unexpected character '") + c + "'");
    }
    return v;
  }
  std::string string() {
    ++i_;  // opening quote
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (static_cast<unsigned char>(c) < 0x20) fail("control character in string");
      if (c == '\\') {
        if (i_ >= s_.size()) fail("unterminated escape");
        const char e = s_[i_++];
        switch (e) {
          case '"': out += '"'; break;
          case '\\': out += '\\'; break;
          case '/': out += '/'; break;
          case 'b': out += '\b'; break;
          case 'f': out += '\f'; break;
          case 'n': out += '\n'; break;
          case 'r': out += '\r'; break;
          case 't': out += '\t'; break;
          case 'u': {
            if (i_ + 4 > s_.size()) fail("short \\u escape");
            unsigned cp = 0;  // exactly four hex digits (std::stoul would accept a sign or stop early, or throw its own exception)
            for (std::size_t k = 0; k < 4; ++k) {
              const char h = s_[i_ + k];
              const int d = h >= '0' && h <= '9' ? h - '0' : h >= 'a' && h <= 'f' ? h - 'a' + 10 : h >= 'A' && h <= 'F' ? h - 'A' + 10 : -1;
              if (d < 0) fail("\\u escape needs four hex digits");
              cp = cp * 16 + static_cast<unsigned>(d);
            }
            i_ += 4;
            if (cp < 0x80) out += static_cast<char>(cp);
            else if (cp < 0x800) out += static_cast<char>(0xC0 | (cp >> 6)), out += static_cast<char>(0x80 | (cp & 0x3F));
            else
              out += static_cast<char>(0xE0 | (cp >> 12)), out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F)),
                  out += static_cast<char>(0x80 | (cp & 0x3F));
            break;
          }
          default: fail(std::string("bad escape '\\") + e + "'");
        }
      } else {
        out += c;
      }
    }
    if (i_ >= s_.size()) fail("unterminated string");
    ++i_;
    return out;
  }
  const std::string& s_;
  std::string what_;
  std::size_t i_ = 0;
};

/// JSON string literal of \p s.
inline std::string json_quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

/// Writes a file to \p path atomically: \p fill(FILE*) writes a temporary file beside it (returning
/// false on a failed write), which is flushed and synced, then renamed over \p path.
template <class Fill>
void write_file_atomic_with(const std::string& path, Fill&& fill) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error("cannot write '" + path + "': cannot create '" + tmp + "': " + std::strerror(errno));
  const bool ok = fill(f) && std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const int err = ok ? 0 : errno;
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    const std::string why = std::strerror(ok ? errno : err);
    std::remove(tmp.c_str());
    throw Error("cannot write '" + path + "': writing '" + tmp + "' failed (" + why + "); the previous file is untouched");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw Error("cannot write '" + path + "': rename failed: " + why);
  }
}
/// Writes \p bytes to \p path atomically (write_file_atomic_with).
inline void write_file_atomic(const std::string& path, const std::string& bytes) {
  write_file_atomic_with(path, [&](std::FILE* f) { return std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size(); });
}
}  // namespace internal

/// Element types of safetensors tensors used here.
enum class DType { kF32, kF64, kI64, kU64, kU8 };

/// The safetensors name of \p t ("F32", ...).
inline const char* dtype_name(DType t) {
  switch (t) {
    case DType::kF32: return "F32";
    case DType::kF64: return "F64";
    case DType::kI64: return "I64";
    case DType::kU64: return "U64";
    default: return "U8";
  }
}
/// Bytes per element of \p t.
inline std::size_t dtype_size(DType t) { return t == DType::kU8 ? 1 : t == DType::kF32 ? 4 : 8; }

/// C++ type → DType.
template <class T> struct DTypeOf;
template <> struct DTypeOf<float> { static constexpr DType value = DType::kF32; };    ///< float
template <> struct DTypeOf<double> { static constexpr DType value = DType::kF64; };   ///< double
template <> struct DTypeOf<std::int64_t> { static constexpr DType value = DType::kI64; };   ///< int64
template <> struct DTypeOf<std::uint64_t> { static constexpr DType value = DType::kU64; };  ///< uint64
template <> struct DTypeOf<std::uint8_t> { static constexpr DType value = DType::kU8; };    ///< uint8

/// Collects tensors and metadata, then writes one safetensors file atomically.
class SafetensorsWriter {
 public:
  /// Adds tensor \p name of \p shape from \p n elements at \p data (copied now).
  template <class T>
  void add(const std::string& name, std::vector<std::int64_t> shape, const T* data, std::size_t n) {
    check(name, shape, n);
    tensors_.push_back(Entry{name, DTypeOf<T>::value, std::move(shape), std::string(reinterpret_cast<const char*>(data), n * sizeof(T)), nullptr, 0});
  }
  /// Adds tensor \p name like add(), without copying it: \p data must stay valid and unchanged
  /// until the last bytes() or write(). For tensors of gigabytes (a demonstrations file), which
  /// write() streams to the file with no copy in memory.
  template <class T>
  void add_view(const std::string& name, std::vector<std::int64_t> shape, const T* data, std::size_t n) {
    check(name, shape, n);
    tensors_.push_back(Entry{name, DTypeOf<T>::value, std::move(shape), std::string(), reinterpret_cast<const char*>(data), n * sizeof(T)});
  }
  /// Adds a metadata string.
  void metadata(const std::string& key, const std::string& value) { meta_[key] = value; }
  /// The file's bytes.
  std::string bytes() const {
    std::string out = head();
    for (const auto& t : tensors_) out.append(t.bytes(), t.size());
    return out;
  }
  /// Writes the file to \p path atomically, streaming the tensors (no copy of the file in memory).
  void write(const std::string& path) const {
    const std::string h = head();
    internal::write_file_atomic_with(path, [&](std::FILE* f) {
      if (std::fwrite(h.data(), 1, h.size(), f) != h.size()) return false;
      for (const auto& t : tensors_)
        if (t.size() && std::fwrite(t.bytes(), 1, t.size(), f) != t.size()) return false;
      return true;
    });
  }

 private:
  // The length field and the JSON header, padded to 8 bytes.
  std::string head() const {
    if (!internal::little_endian()) throw Error("safetensors: big-endian hosts are not supported");
    std::string header = "{";
    bool first = true;
    if (!meta_.empty()) {
      header += "\"__metadata__\":{";
      for (auto it = meta_.begin(); it != meta_.end(); ++it)
        header += (it == meta_.begin() ? "" : ",") + internal::json_quote(it->first) + ":" + internal::json_quote(it->second);
      header += "}";
      first = false;
    }
    std::size_t offset = 0;
    for (const auto& t : tensors_) {
      header += (first ? "" : ",") + internal::json_quote(t.name) + ":{\"dtype\":\"" + dtype_name(t.dtype) + "\",\"shape\":[";
      for (std::size_t i = 0; i < t.shape.size(); ++i) header += (i ? "," : "") + std::to_string(t.shape[i]);
      header += "],\"data_offsets\":[" + std::to_string(offset) + "," + std::to_string(offset + t.size()) + "]}";
      offset += t.size();
      first = false;
    }
    header += "}";
    while (header.size() % 8) header += ' ';  // align the data (the format allows trailing spaces)
    std::string out(8, '\0');
    const std::uint64_t n = header.size();
    std::memcpy(&out[0], &n, 8);
    out += header;
    return out;
  }
  struct Entry {
    std::string name;
    DType dtype;
    std::vector<std::int64_t> shape;
    std::string data;              // the copy of add()
    const char* view = nullptr;    // or the caller's bytes (add_view)
    std::size_t view_size = 0;
    const char* bytes() const { return view ? view : data.data(); }
    std::size_t size() const { return view ? view_size : data.size(); }
  };
  void check(const std::string& name, const std::vector<std::int64_t>& shape, std::size_t n) const {
    std::int64_t count = 1;
    for (auto d : shape) count *= d;
    if (count != static_cast<std::int64_t>(n))
      throw Error("safetensors: tensor '" + name + "' has " + std::to_string(n) + " elements for its shape");
    for (const auto& t : tensors_)
      if (t.name == name) throw Error("safetensors: duplicate tensor '" + name + "'");
  }
  std::vector<Entry> tensors_;
  std::map<std::string, std::string> meta_;
};

/// A validated safetensors file held in memory.
class SafetensorsFile {
 public:
  /// One tensor's description.
  struct Tensor {
    DType dtype;                      ///< Element type.
    std::vector<std::int64_t> shape;  ///< Shape.
    std::size_t begin = 0, end = 0;   ///< Byte range in the data section.
  };

  /// Reads and validates \p path; throws ppo::Error naming the file and the fault.
  static SafetensorsFile load(const std::string& path) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) throw Error("cannot open '" + path + "'");
    const std::streamoff size = in.tellg();
    if (size < 0) throw Error("cannot read '" + path + "'");
    std::string bytes(static_cast<std::size_t>(size), '\0');  // one copy of the file in memory
    in.seekg(0);
    if (!in.read(bytes.data(), size)) throw Error("cannot read '" + path + "': read error");
    return parse(std::move(bytes), path);
  }

  /// Validates \p bytes as a safetensors file; \p what names it in errors.
  static SafetensorsFile parse(std::string bytes, const std::string& what) {
    if (!internal::little_endian()) throw Error("safetensors: big-endian hosts are not supported");
    SafetensorsFile f;
    f.what_ = what;
    if (bytes.size() < 8) throw Error("'" + what + "': truncated (" + std::to_string(bytes.size()) + " bytes, no header length)");
    std::uint64_t n = 0;
    std::memcpy(&n, bytes.data(), 8);
    if (n > bytes.size() - 8) throw Error("'" + what + "': header length " + std::to_string(n) + " exceeds the file (" + std::to_string(bytes.size()) + " bytes): truncated or corrupt");
    if (n > (std::uint64_t(100) << 20)) throw Error("'" + what + "': header length " + std::to_string(n) + " over the 100 MB limit");
    const internal::Json root = internal::JsonParser(bytes.substr(8, n), "'" + what + "' header").parse();
    if (root.type != internal::Json::Type::kObject) throw Error("'" + what + "': header is not a JSON object");
    const std::size_t data_size = bytes.size() - 8 - n;
    std::vector<std::pair<std::size_t, std::size_t>> ranges;
    for (const auto& m : root.members) {
      const std::string& name = m.first;
      const internal::Json& v = m.second;
      if (name == "__metadata__") {
        if (v.type != internal::Json::Type::kObject) throw Error("'" + what + "': __metadata__ is not an object");
        for (const auto& kv : v.members) {
          if (kv.second.type != internal::Json::Type::kString)
            throw Error("'" + what + "': metadata '" + kv.first + "' is not a string");
          f.meta_[kv.first] = kv.second.text;
        }
        continue;
      }
      auto bad = [&](const std::string& why) { return Error("'" + what + "': tensor '" + name + "': " + why); };
      if (v.type != internal::Json::Type::kObject) throw bad("entry is not an object");
      const internal::Json* dt = v.find("dtype");
      const internal::Json* sh = v.find("shape");
      const internal::Json* of = v.find("data_offsets");
      if (!dt || dt->type != internal::Json::Type::kString) throw bad("missing or non-string 'dtype'");
      if (!sh || sh->type != internal::Json::Type::kArray) throw bad("missing or non-array 'shape'");
      if (!of || of->type != internal::Json::Type::kArray || of->items.size() != 2) throw bad("'data_offsets' must be [begin, end]");
      Tensor t;
      if (dt->text == "F32") t.dtype = DType::kF32;
      else if (dt->text == "F64") t.dtype = DType::kF64;
      else if (dt->text == "I64") t.dtype = DType::kI64;
      else if (dt->text == "U64") t.dtype = DType::kU64;
      else if (dt->text == "U8") t.dtype = DType::kU8;
      else throw bad("unsupported dtype '" + dt->text + "'");
      std::uint64_t count = 1;
      for (const auto& d : sh->items) {
        const std::uint64_t x = as_index(d, [&] { return bad("shape entries must be non-negative integers"); });
        if (x > (std::uint64_t(1) << 40) || (x && count > (std::uint64_t(1) << 40) / x)) throw bad("shape too large");
        count *= x;
        t.shape.push_back(static_cast<std::int64_t>(x));
      }
      t.begin = as_index(of->items[0], [&] { return bad("offsets must be non-negative integers"); });
      t.end = as_index(of->items[1], [&] { return bad("offsets must be non-negative integers"); });
      if (t.begin > t.end || t.end > data_size)
        throw bad("data_offsets [" + std::to_string(t.begin) + ", " + std::to_string(t.end) + "] outside the " +
                  std::to_string(data_size) + "-byte data section (truncated or corrupt)");
      if (t.end - t.begin != count * dtype_size(t.dtype))
        throw bad("shape needs " + std::to_string(count * dtype_size(t.dtype)) + " bytes, offsets give " +
                  std::to_string(t.end - t.begin));
      ranges.emplace_back(t.begin, t.end);
      f.tensors_[name] = std::move(t);
    }
    std::sort(ranges.begin(), ranges.end());
    std::size_t at = 0;
    for (const auto& r : ranges) {
      if (r.first != at) throw Error("'" + what + "': tensor data has a " + std::string(r.first < at ? "overlap" : "hole") + " at byte " + std::to_string(std::min(r.first, at)));
      at = r.second;
    }
    if (at != data_size) throw Error("'" + what + "': " + std::to_string(data_size - at) + " bytes after the last tensor");
    f.offset_ = 8 + n;
    f.data_ = std::move(bytes);  // the tensors start at offset_
    return f;
  }

  /// True if tensor \p name exists.
  bool contains(const std::string& name) const { return tensors_.count(name) > 0; }
  /// Tensor names and descriptions.
  const std::map<std::string, Tensor>& tensors() const { return tensors_; }
  /// Metadata value of \p key, or \p fallback.
  std::string metadata(const std::string& key, const std::string& fallback = "") const {
    auto it = meta_.find(key);
    return it == meta_.end() ? fallback : it->second;
  }
  /// Copies tensor \p name into \p out (n elements), checking that it exists with dtype T and \p shape.
  template <class T>
  void read(const std::string& name, const std::vector<std::int64_t>& shape, T* out, std::size_t n) const {
    auto it = tensors_.find(name);
    if (it == tensors_.end()) throw Error("'" + what_ + "': missing tensor '" + name + "'");
    const Tensor& t = it->second;
    if (t.dtype != DTypeOf<T>::value)
      throw Error("'" + what_ + "': tensor '" + name + "' has dtype " + dtype_name(t.dtype) + ", expected " +
                  dtype_name(DTypeOf<T>::value));
    if (t.shape != shape) throw Error("'" + what_ + "': tensor '" + name + "' has shape " + shape_string(t.shape) +
                                      ", expected " + shape_string(shape));
    if ((t.end - t.begin) != n * sizeof(T)) throw Error("'" + what_ + "': tensor '" + name + "' size mismatch");
    std::memcpy(out, data_.data() + offset_ + t.begin, n * sizeof(T));
  }
  /// The file name used in errors.
  const std::string& what() const { return what_; }

  /// "[a, b, c]".
  static std::string shape_string(const std::vector<std::int64_t>& s) {
    std::string out = "[";
    for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
    return out + "]";
  }

 private:
  template <class F>
  static std::uint64_t as_index(const internal::Json& j, F err) {
    if (j.type != internal::Json::Type::kNumber || j.text.empty() || j.text[0] == '-' ||
        j.text.find_first_not_of("0123456789") != std::string::npos || j.text.size() > 18)
      throw err();
    return std::stoull(j.text);
  }
  std::string what_;
  std::map<std::string, Tensor> tensors_;
  std::map<std::string, std::string> meta_;
  std::string data_;        // the whole file
  std::size_t offset_ = 0;  // where its tensor data starts
};

}  // namespace ppo
