// Durable file writes and file fingerprints. A durable write goes to a temporary name, is flushed
// to the disk (fsync), then renamed over the final name and the folder flushed, so that a reader —
// or a run resumed after a kill or a power loss — finds the old file or the new one, never a part.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace atlasgs {

// std::filesystem::create_directories with this project's error: "<dir>: cannot create the folder
// (<reason>)", naming the folder asked for (the library's message puts the reason first and names
// the first component it could not make).
void CreateFolders(const std::filesystem::path& dir);

// The temporary name a durable write of `path` uses: same folder, so the rename stays atomic.
std::filesystem::path TemporaryPathFor(const std::filesystem::path& path);

// Flushes `tmp` (complete) to the disk and renames it to `path`; throws naming the file on failure
// (a full disk, an unwritable folder), removing `tmp`.
void CommitFile(const std::filesystem::path& tmp, const std::filesystem::path& path);

// Writes `bytes` to `path` as they are (not durable by itself); throws naming the file when the
// disk is full or the folder is not writable, leaving no partial file.
void WriteFileBytes(const std::filesystem::path& path, const void* data, size_t size);
inline void WriteFileBytes(const std::filesystem::path& path, const std::string& bytes) {
  WriteFileBytes(path, bytes.data(), bytes.size());
}

// Writes `bytes` to TemporaryPathFor(path) and renames it over `path` (no fsync: for outputs that a
// kill may lose but must never leave half-written, e.g. rendered images); throws naming the file when
// the disk is full, leaving the previous file.
void WriteFileBytesAtomic(const std::filesystem::path& path, const void* data, size_t size);
inline void WriteFileBytesAtomic(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  WriteFileBytesAtomic(path, bytes.data(), bytes.size());
}

// Writes `bytes` to `path` durably (TemporaryPathFor + CommitFile).
void WriteFileBytesDurable(const std::filesystem::path& path, const void* data, size_t size);
inline void WriteTextFileDurable(const std::filesystem::path& path, const std::string& text) {
  WriteFileBytesDurable(path, text.data(), text.size());
}

// FNV-1a 64 of the file's bytes, and its size; throws naming the file when it cannot be read.
struct FileFingerprint {
  uint64_t fnv1a64 = 0;
  uint64_t bytes = 0;
  bool operator==(const FileFingerprint& o) const { return fnv1a64 == o.fnv1a64 && bytes == o.bytes; }
};
FileFingerprint FingerprintFile(const std::filesystem::path& path);
std::string ToString(const FileFingerprint& f);             // "fnv1a64 <16 hex digits> <bytes>"
bool ParseFingerprint(const std::string& text, FileFingerprint* f);

}  // namespace atlasgs
