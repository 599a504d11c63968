#include "atlasgs/sfm/colmap_database.h"

#include <sqlite3.h>

#include <algorithm>
#include <cstring>
#include <memory>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StatementFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;
using Statement = std::unique_ptr<sqlite3_stmt, StatementFinalizer>;

Statement Prepare(sqlite3* db, const fs::path& path, const char* sql) {
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v2(db, sql, -1, &stmt, nullptr);
  ATLASGS_CHECK(rc == SQLITE_OK, path.string(), ": not a COLMAP database (", sqlite3_errmsg(db), " in '", sql, "')");
  return Statement(stmt);
}

// Steps `stmt` once: true for a row, false when done; throws on an error.
bool Step(sqlite3* db, sqlite3_stmt* stmt, const fs::path& path) {
  const int rc = sqlite3_step(stmt);
  if (rc == SQLITE_ROW) return true;
  ATLASGS_CHECK(rc == SQLITE_DONE, path.string(), ": read error: ", sqlite3_errmsg(db));
  return false;
}

int64_t CountRows(sqlite3* db, const fs::path& path, const char* sql) {
  Statement stmt = Prepare(db, path, sql);
  ATLASGS_CHECK(Step(db, stmt.get(), path), path.string(), ": '", sql, "' returned no row");
  return sqlite3_column_int64(stmt.get(), 0);
}

}  // namespace

const ColmapDatabaseImage* ColmapDatabase::FindImage(const std::string& name) const {
  for (const auto& image : images)
    if (image.name == name) return &image;
  return nullptr;
}

ColmapDatabase ReadColmapDatabase(const fs::path& path) {
  ATLASGS_CHECK(fs::is_regular_file(path), path.string(), ": database not found");
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
  Db db(raw);
  ATLASGS_CHECK(rc == SQLITE_OK, path.string(), ": cannot open database: ", raw ? sqlite3_errmsg(raw) : "out of memory");

  ColmapDatabase out;
  {
    Statement s = Prepare(db.get(), path, "SELECT camera_id, model, width, height, params FROM cameras");
    while (Step(db.get(), s.get(), path)) {
      ColmapDatabaseCamera camera;
      camera.camera_id = static_cast<uint32_t>(sqlite3_column_int64(s.get(), 0));
      camera.model_id = sqlite3_column_int(s.get(), 1);
      camera.width = static_cast<uint64_t>(sqlite3_column_int64(s.get(), 2));
      camera.height = static_cast<uint64_t>(sqlite3_column_int64(s.get(), 3));
      // params: the raw little-endian doubles, as COLMAP writes the blob.
      const int bytes = sqlite3_column_bytes(s.get(), 4);
      ATLASGS_CHECK(bytes % sizeof(double) == 0, path.string(), ": camera ", camera.camera_id,
                    " has a params blob of ", bytes, " bytes");
      camera.params.resize(bytes / sizeof(double));
      if (bytes > 0) std::memcpy(camera.params.data(), sqlite3_column_blob(s.get(), 4), bytes);
      out.cameras[camera.camera_id] = std::move(camera);
    }
  }
  {
    Statement s = Prepare(db.get(), path,
                          "SELECT images.image_id, images.camera_id, images.name, IFNULL(keypoints.rows, 0) "
                          "FROM images LEFT JOIN keypoints ON images.image_id = keypoints.image_id "
                          "ORDER BY images.image_id");
    while (Step(db.get(), s.get(), path)) {
      ColmapDatabaseImage image;
      image.image_id = static_cast<uint32_t>(sqlite3_column_int64(s.get(), 0));
      image.camera_id = static_cast<uint32_t>(sqlite3_column_int64(s.get(), 1));
      const unsigned char* name = sqlite3_column_text(s.get(), 2);
      image.name = name ? reinterpret_cast<const char*>(name) : "";
      image.num_keypoints = sqlite3_column_int64(s.get(), 3);
      out.images.push_back(std::move(image));
    }
  }
  out.num_matched_pairs = CountRows(db.get(), path, "SELECT COUNT(*) FROM matches WHERE rows > 0");
  out.num_verified_pairs = CountRows(db.get(), path, "SELECT COUNT(*) FROM two_view_geometries WHERE rows > 0");
  return out;
}

}  // namespace atlasgs
