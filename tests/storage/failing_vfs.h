#pragma once

// A VFS shim for fault injection: it forwards every call to the default VFS, and once armed it
// fails the database file's xSync with SQLITE_IOERR_FSYNC and drops its xWrite (returns OK without
// writing: the pages a failed write-back loses), as a disk does when its write-back fails. The WAL
// and the other files are never touched. Registered as the default VFS for the test process, so
// every connection the store opens goes through it.
#include <sqlite3.h>

#include <atomic>

namespace pedonav::storage::testing {

class FailingVfs {
 public:
  // Arms or disarms the failure (of every main database file).
  static void arm(bool on) { armed().store(on); }
  static int failed_syncs() { return failed_syncs_count().load(); }

  // Installs the shim once as the default VFS.
  static void install() {
    static const bool installed = [] {
      static sqlite3_vfs vfs = *sqlite3_vfs_find(nullptr);
      base() = sqlite3_vfs_find(nullptr);
      vfs.zName = "pedonav_failing";
      vfs.szOsFile = static_cast<int>(sizeof(File)) + base()->szOsFile;
      vfs.xOpen = &open;
      return sqlite3_vfs_register(&vfs, 1) == SQLITE_OK;
    }();
    (void)installed;
  }

 private:
  struct File {
    sqlite3_file base;  // pMethods: ours
    bool is_main_db = false;
    sqlite3_file* real() { return reinterpret_cast<sqlite3_file*>(this + 1); }
  };

  static std::atomic<bool>& armed() {
    static std::atomic<bool> on{false};
    return on;
  }
  static std::atomic<int>& failed_syncs_count() {
    static std::atomic<int> count{0};
    return count;
  }
  static sqlite3_vfs*& base() {
    static sqlite3_vfs* vfs = nullptr;
    return vfs;
  }
  static File& self(sqlite3_file* file) { return *reinterpret_cast<File*>(file); }

  static int open(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* file, int flags,
                  int* out_flags) {
    File& shim = self(file);
    shim.is_main_db = (flags & SQLITE_OPEN_MAIN_DB) != 0;
    const int rc = base()->xOpen(base(), name, shim.real(), flags, out_flags);
    shim.base.pMethods = rc == SQLITE_OK ? &methods() : nullptr;
    return rc;
  }

  static const sqlite3_io_methods& methods() {
    static const sqlite3_io_methods io = [] {
      sqlite3_io_methods m{};
      m.iVersion = 3;
      m.xClose = [](sqlite3_file* f) { return self(f).real()->pMethods->xClose(self(f).real()); };
      m.xRead = [](sqlite3_file* f, void* data, int n, sqlite3_int64 offset) {
        return self(f).real()->pMethods->xRead(self(f).real(), data, n, offset);
      };
      m.xWrite = [](sqlite3_file* f, const void* data, int n, sqlite3_int64 offset) {
        if (self(f).is_main_db && armed().load()) return SQLITE_OK;  // lost in write-back
        return self(f).real()->pMethods->xWrite(self(f).real(), data, n, offset);
      };
      m.xTruncate = [](sqlite3_file* f, sqlite3_int64 size) {
        return self(f).real()->pMethods->xTruncate(self(f).real(), size);
      };
      m.xSync = [](sqlite3_file* f, int flags) {
        if (self(f).is_main_db && armed().load()) {
          failed_syncs_count().fetch_add(1);
          return SQLITE_IOERR_FSYNC;
        }
        return self(f).real()->pMethods->xSync(self(f).real(), flags);
      };
      m.xFileSize = [](sqlite3_file* f, sqlite3_int64* size) {
        return self(f).real()->pMethods->xFileSize(self(f).real(), size);
      };
      m.xLock = [](sqlite3_file* f, int lock) {
        return self(f).real()->pMethods->xLock(self(f).real(), lock);
      };
      m.xUnlock = [](sqlite3_file* f, int lock) {
        return self(f).real()->pMethods->xUnlock(self(f).real(), lock);
      };
      m.xCheckReservedLock = [](sqlite3_file* f, int* out) {
        return self(f).real()->pMethods->xCheckReservedLock(self(f).real(), out);
      };
      m.xFileControl = [](sqlite3_file* f, int op, void* arg) {
        if (op == SQLITE_FCNTL_FILE_POINTER) {  // the checkpointer syncs through this: the shim
          *static_cast<sqlite3_file**>(arg) = f;
          return SQLITE_OK;
        }
        return self(f).real()->pMethods->xFileControl(self(f).real(), op, arg);
      };
      m.xSectorSize = [](sqlite3_file* f) {
        return self(f).real()->pMethods->xSectorSize(self(f).real());
      };
      m.xDeviceCharacteristics = [](sqlite3_file* f) {
        return self(f).real()->pMethods->xDeviceCharacteristics(self(f).real());
      };
      m.xShmMap = [](sqlite3_file* f, int page, int size, int extend, void volatile** out) {
        return self(f).real()->pMethods->xShmMap(self(f).real(), page, size, extend, out);
      };
      m.xShmLock = [](sqlite3_file* f, int offset, int n, int flags) {
        return self(f).real()->pMethods->xShmLock(self(f).real(), offset, n, flags);
      };
      m.xShmBarrier = [](sqlite3_file* f) {
        self(f).real()->pMethods->xShmBarrier(self(f).real());
      };
      m.xShmUnmap = [](sqlite3_file* f, int del) {
        return self(f).real()->pMethods->xShmUnmap(self(f).real(), del);
      };
      m.xFetch = [](sqlite3_file* f, sqlite3_int64 offset, int n, void** out) {
        *out = nullptr;  // no memory map: every read goes through xRead
        (void)f;
        (void)offset;
        (void)n;
        return SQLITE_OK;
      };
      m.xUnfetch = [](sqlite3_file*, sqlite3_int64, void*) { return SQLITE_OK; };
      return m;
    }();
    return io;
  }
};

}  // namespace pedonav::storage::testing
