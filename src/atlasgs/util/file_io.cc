#include "atlasgs/util/file_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

// fsync of a file or a folder; `what` names it in the error.
void Sync(const fs::path& path, int flags) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  ATLASGS_CHECK(fd >= 0, path.string(), ": cannot open to flush it to disk (", std::strerror(errno), ")");
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  ATLASGS_CHECK(rc == 0, path.string(), ": cannot flush to disk (", std::strerror(err), ")");
}

// Renames the complete `tmp` over `path`; on failure removes `tmp` and throws naming `path`.
void RenameOver(const fs::path& tmp, const fs::path& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(StrCat(path.string(), ": cannot replace it (", ec.message(), ")"));
  }
}

}  // namespace

void CreateFolders(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(StrCat(dir.string(), ": cannot create the folder (", ec.message(), ")"));
}

fs::path TemporaryPathFor(const fs::path& path) { return path.string() + ".tmp"; }

void CommitFile(const fs::path& tmp, const fs::path& path) {
  std::error_code ec;
  try {
    Sync(tmp, O_RDONLY);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  RenameOver(tmp, path);
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  Sync(dir, O_RDONLY | O_DIRECTORY);
}

void WriteFileBytes(const fs::path& path, const void* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  ATLASGS_CHECK(out.good(), path.string(), ": cannot open for writing (", std::strerror(errno), ")");
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.flush();
  if (!out.good()) {
    out.close();
    std::error_code ec;
    fs::remove(path, ec);
    throw Error(StrCat(path.string(), ": write error (disk full or over the file-size limit?)"));
  }
}

void WriteFileBytesAtomic(const fs::path& path, const void* data, size_t size) {
  const fs::path tmp = TemporaryPathFor(path);
  WriteFileBytes(tmp, data, size);
  RenameOver(tmp, path);
}

void WriteFileBytesDurable(const fs::path& path, const void* data, size_t size) {
  const fs::path tmp = TemporaryPathFor(path);
  WriteFileBytes(tmp, data, size);
  CommitFile(tmp, path);
}

FileFingerprint FingerprintFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  ATLASGS_CHECK(in.good(), path.string(), ": cannot open for reading");
  FileFingerprint f;
  f.fnv1a64 = 0xcbf29ce484222325ull;  // the FNV-1a 64 offset basis
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      f.fnv1a64 = (f.fnv1a64 ^ static_cast<unsigned char>(buf[i])) * 0x100000001b3ull;  // the FNV 64 prime
    }
    f.bytes += static_cast<uint64_t>(n);
  }
  ATLASGS_CHECK(in.eof(), path.string(), ": read error");
  return f;
}

std::string ToString(const FileFingerprint& f) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "fnv1a64 %016" PRIx64 " %" PRIu64, f.fnv1a64, f.bytes);
  return buf;
}

bool ParseFingerprint(const std::string& text, FileFingerprint* f) {
  std::istringstream in(text);
  std::string kind, hex;
  uint64_t bytes = 0;
  if (!(in >> kind >> hex >> bytes) || kind != "fnv1a64" || hex.size() != 16) return false;
  char* end = nullptr;
  const uint64_t value = std::strtoull(hex.c_str(), &end, 16);
  if (end != hex.c_str() + hex.size()) return false;
  f->fnv1a64 = value;
  f->bytes = bytes;
  return true;
}

}  // namespace atlasgs
