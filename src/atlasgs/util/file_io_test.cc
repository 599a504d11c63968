#include "atlasgs/util/file_io.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(FileIo, DurableWriteReplacesTheFileAndLeavesNoTemporary) {
  const fs::path dir = MakeTestDir();
  WriteTextFileDurable(dir / "a.txt", "first\n");
  WriteTextFileDurable(dir / "a.txt", "second\n");
  EXPECT_EQ(ReadAll(dir / "a.txt"), "second\n");
  EXPECT_FALSE(fs::exists(TemporaryPathFor(dir / "a.txt")));
}

TEST(FileIo, WriteIntoAMissingFolderNamesTheFile) {
  const fs::path dir = MakeTestDir();
  try {
    WriteTextFileDurable(dir / "missing" / "a.txt", "x");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((dir / "missing" / "a.txt.tmp").string() + ": cannot open for writing (No such file"),
              std::string::npos) << what;
  }
}

TEST(FileIo, CreateFoldersNamesTheFolderAndTheReason) {
  const fs::path dir = MakeTestDir();
  CreateFolders(dir / "a" / "b");
  EXPECT_TRUE(fs::is_directory(dir / "a" / "b"));
  CreateFolders(dir / "a" / "b");  // already there: no error
  WriteTextFileDurable(dir / "file", "x");
  try {
    CreateFolders(dir / "file" / "sub");  // root or not, a folder cannot be made inside a file
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind((dir / "file" / "sub").string() + ": cannot create the folder (", 0), 0u) << what;
    EXPECT_NE(what.find("Not a directory"), std::string::npos) << what;
  }
}

TEST(FileIo, FingerprintIsFnv1a64AndChangesWithOneBit) {
  const fs::path dir = MakeTestDir();
  WriteTextFileDurable(dir / "empty", "");
  WriteTextFileDurable(dir / "a", "a");
  WriteTextFileDurable(dir / "b", "b");
  // Published FNV-1a 64 test vectors.
  EXPECT_EQ(FingerprintFile(dir / "empty").fnv1a64, 0xcbf29ce484222325ull);
  EXPECT_EQ(FingerprintFile(dir / "a").fnv1a64, 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(FingerprintFile(dir / "a").bytes, 1u);
  // A file larger than the read buffer, then the same with one bit flipped in the second block.
  std::string big(3 << 20, 'x');
  WriteTextFileDurable(dir / "big", big);
  const FileFingerprint f = FingerprintFile(dir / "big");
  EXPECT_EQ(f.bytes, big.size());
  big[(1 << 20) + 17] ^= 1;
  WriteTextFileDurable(dir / "big", big);
  EXPECT_FALSE(FingerprintFile(dir / "big") == f);
  EXPECT_THROW(FingerprintFile(dir / "nope"), Error);
}

TEST(FileIo, FingerprintTextRoundTripsAndRejectsMalformed) {
  const FileFingerprint f{0x0123456789abcdefull, 42};
  EXPECT_EQ(ToString(f), "fnv1a64 0123456789abcdef 42");
  FileFingerprint g;
  ASSERT_TRUE(ParseFingerprint(ToString(f) + "\n", &g));
  EXPECT_TRUE(f == g);
  EXPECT_FALSE(ParseFingerprint("", &g));
  EXPECT_FALSE(ParseFingerprint("crc32 0123456789abcdef 42", &g));
  EXPECT_FALSE(ParseFingerprint("fnv1a64 0123456789abcdeg 42", &g));
  EXPECT_FALSE(ParseFingerprint("fnv1a64 0123 42", &g));
  EXPECT_FALSE(ParseFingerprint("fnv1a64 0123456789abcdef", &g));
}

}  // namespace
}  // namespace atlasgs
