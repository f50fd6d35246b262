#include "formats/file_io.h"

#include <fmt/format.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <optional>
#include <new>
#include <random>
#include <utility>
#include <system_error>
#include <thread>

#ifdef _WIN32
#include <windows.h>
#else
#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#endif

namespace odoru::formats {
namespace fs = std::filesystem;

std::string path_utf8(const fs::path& path) {
  const std::u8string s = path.u8string();
  return std::string(s.begin(), s.end());
}

fs::path path_from_utf8(std::string_view utf8) { return fs::path(std::u8string(utf8.begin(), utf8.end())); }

namespace {

Diagnostic open_error(std::string what, Problem p) { return Diagnostic{std::move(what), "open", 0, 0, p}; }
Diagnostic write_error(std::string what, Problem p) { return Diagnostic{std::move(what), "write", 0, 0, p}; }

Diagnostic too_large(std::uint64_t size) {
  return open_error(fmt::format("file is {} bytes; odoru reads at most {}", size, kMaxInputBytes), Problem::kTooLarge);
}

// ".dance.vmd.1a2b3c4d.tmp" beside the destination.
fs::path temp_name(const fs::path& path) {
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::random_device rd;
  return folder / path_from_utf8(fmt::format(".{}.{:08x}.tmp", path_utf8(path.filename()), rd()));
}

// The test hook of file_io.h: half the bytes are out; say so and wait to be killed.
void stall_if_asked() {
  const char* marker = std::getenv(kStallWriteVariable);
  if (marker == nullptr || *marker == '\0') return;
  { std::FILE* f = std::fopen(marker, "wb"); if (f) std::fclose(f); }
  std::this_thread::sleep_for(std::chrono::seconds(60));
}

#ifdef _WIN32

std::string system_message(DWORD code) {
  wchar_t* buf = nullptr;
  const DWORD n = FormatMessageW(FORMAT_MESSAGE_ALLOCATE_BUFFER | FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS,
                                 nullptr, code, MAKELANGID(LANG_ENGLISH, SUBLANG_ENGLISH_US),
                                 reinterpret_cast<wchar_t*>(&buf), 0, nullptr);
  std::wstring w = n ? std::wstring(buf, n) : std::wstring();
  if (buf) LocalFree(buf);
  while (!w.empty() && (w.back() == L'\n' || w.back() == L'\r' || w.back() == L'.')) w.pop_back();
  std::string s = w.empty() ? fmt::format("system error {}", code) : path_utf8(fs::path(w));
  return s;
}

bool is_lock(DWORD e) { return e == ERROR_SHARING_VIOLATION || e == ERROR_LOCK_VIOLATION; }

struct Handle {
  HANDLE h = INVALID_HANDLE_VALUE;
  ~Handle() { if (h != INVALID_HANDLE_VALUE) CloseHandle(h); }
};

#else

std::string system_message(int e) { return std::strerror(e); }

// Named temporary files in flight, for the signal handler: fixed buffers, so that removing them
// needs nothing but unlink(), which a signal handler may call.
constexpr int kSlots = 16;
char g_temp_paths[kSlots][4096];
std::atomic<bool> g_temp_used[kSlots];

void remove_temps_and_exit(int sig) {
  for (int i = 0; i < kSlots; ++i)
    if (g_temp_used[i].load()) unlink(g_temp_paths[i]);
  signal(sig, SIG_DFL);
  raise(sig);
}

int register_temp(const std::string& path) {
  static const bool installed = [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction sa {};
      sa.sa_handler = remove_temps_and_exit;
      sigemptyset(&sa.sa_mask);
      struct sigaction old {};
      // Only where nobody else handles the signal: a test harness's own handler stays.
      if (sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_DFL) sigaction(sig, &sa, nullptr);
    }
    return true;
  }();
  (void)installed;
  if (path.size() >= sizeof g_temp_paths[0]) return -1;
  for (int i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (g_temp_used[i].compare_exchange_strong(expected, true)) {
      std::memcpy(g_temp_paths[i], path.c_str(), path.size() + 1);
      return i;
    }
  }
  return -1;
}
void unregister_temp(int slot) {
  if (slot >= 0) g_temp_used[slot].store(false);
}

bool write_all(int fd, std::span<const std::uint8_t> bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

#endif

}  // namespace

#ifdef _WIN32

// Opens `path`, checks its size, and reads it whole into room(size) (nullptr from room: not
// enough memory); returns the bytes read, which are fewer when the file shrank meanwhile.
static Result<std::size_t> read_whole(const fs::path& path,
                                      const std::function<std::uint8_t*(std::size_t)>& room) {
  Handle f;
  f.h = CreateFileW(path.c_str(), GENERIC_READ, FILE_SHARE_READ | FILE_SHARE_WRITE | FILE_SHARE_DELETE, nullptr,
                    OPEN_EXISTING, FILE_ATTRIBUTE_NORMAL | FILE_FLAG_SEQUENTIAL_SCAN, nullptr);
  if (f.h == INVALID_HANDLE_VALUE) {
    const DWORD e = GetLastError();
    std::error_code ec;
    if (fs::is_directory(path, ec)) return open_error("is a folder, not a file", Problem::kIsFolder);
    if (e == ERROR_FILE_NOT_FOUND || e == ERROR_PATH_NOT_FOUND || e == ERROR_INVALID_NAME)
      return open_error("no such file", Problem::kNoSuchFile);
    if (is_lock(e)) return open_error("another program has the file open and locked", Problem::kLocked);
    return open_error(fmt::format("cannot open: {}", system_message(e)), Problem::kCannotOpen);
  }
  LARGE_INTEGER size{};
  if (!GetFileSizeEx(f.h, &size)) return open_error("cannot tell the file's size", Problem::kReadFailed);
  if (static_cast<std::uint64_t>(size.QuadPart) > kMaxInputBytes) return too_large(static_cast<std::uint64_t>(size.QuadPart));
  const std::size_t want_all = static_cast<std::size_t>(size.QuadPart);
  std::uint8_t* const dst = room(want_all);
  if (dst == nullptr && want_all != 0) return open_error("not enough memory to read the file", Problem::kTooLarge);
  std::size_t done = 0;
  while (done < want_all) {
    DWORD got = 0;
    const DWORD want = static_cast<DWORD>(std::min<std::size_t>(want_all - done, 1u << 30));
    if (!ReadFile(f.h, dst + done, want, &got, nullptr)) {
      const DWORD e = GetLastError();
      if (is_lock(e)) return open_error("another program has the file open and locked", Problem::kLocked);
      return Diagnostic{fmt::format("read failed: {}", system_message(e)), "open", done, 0, Problem::kReadFailed};
    }
    if (got == 0) break;
    done += got;
  }
  return done;
}

Result<Done> write_file_atomic(const fs::path& path, std::span<const std::uint8_t> bytes, Overwrite overwrite) {
  std::error_code ec;
  if (overwrite == Overwrite::kRefuse && fs::exists(path, ec))
    return write_error("output exists; pass --force to overwrite it", Problem::kOutputExists);
  const fs::path tmp = temp_name(path);
  {
    Handle f;
    f.h = CreateFileW(tmp.c_str(), GENERIC_WRITE | DELETE, FILE_SHARE_DELETE, nullptr, CREATE_NEW,
                      FILE_ATTRIBUTE_NORMAL, nullptr);
    if (f.h == INVALID_HANDLE_VALUE) {
      return write_error(fmt::format("cannot create a file in {}: {}", path_utf8(tmp.parent_path()),
                                     system_message(GetLastError())),
                         Problem::kCannotCreate);
    }
    // Delete-pending while it is written: if the process dies now, Windows removes the file.
    FILE_DISPOSITION_INFO pending{TRUE};
    SetFileInformationByHandle(f.h, FileDispositionInfo, &pending, sizeof pending);
    auto put = [&](std::span<const std::uint8_t> part) {
      std::size_t done = 0;
      while (done < part.size()) {
        DWORD wrote = 0;
        const DWORD n = static_cast<DWORD>(std::min<std::size_t>(part.size() - done, 1u << 30));
        if (!WriteFile(f.h, part.data() + done, n, &wrote, nullptr) || wrote == 0) return false;
        done += wrote;
      }
      return true;
    };
    const std::size_t half = bytes.size() / 2;
    bool ok = put(bytes.first(half));
    if (ok) stall_if_asked();
    ok = ok && put(bytes.subspan(half)) && FlushFileBuffers(f.h);
    if (!ok) return write_error("write failed (disk full?)", Problem::kWriteFailed);  // still delete-pending
    FILE_DISPOSITION_INFO keep{FALSE};
    if (!SetFileInformationByHandle(f.h, FileDispositionInfo, &keep, sizeof keep))
      return write_error(fmt::format("write failed: {}", system_message(GetLastError())), Problem::kWriteFailed);
  }
  const DWORD flags = MOVEFILE_WRITE_THROUGH | (overwrite == Overwrite::kAllow ? MOVEFILE_REPLACE_EXISTING : 0);
  if (!MoveFileExW(tmp.c_str(), path.c_str(), flags)) {
    const DWORD e = GetLastError();
    DeleteFileW(tmp.c_str());
    if (e == ERROR_ALREADY_EXISTS || e == ERROR_FILE_EXISTS)
      return write_error("output exists; pass --force to overwrite it", Problem::kOutputExists);
    if (is_lock(e) || e == ERROR_ACCESS_DENIED)
      return write_error("another program has the output open; close it there and try again", Problem::kLocked);
    return write_error(fmt::format("cannot rename into place: {}", system_message(e)), Problem::kCannotReplace);
  }
  return Done{};
}

#else

// Opens `path`, checks its size, and reads it whole into room(size) (nullptr from room: not
// enough memory); returns the bytes read, which are fewer when the file shrank meanwhile.
static Result<std::size_t> read_whole(const fs::path& path,
                                      const std::function<std::uint8_t*(std::size_t)>& room) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) return open_error("no such file", Problem::kNoSuchFile);
    return open_error(fmt::format("cannot open: {}", system_message(e)), Problem::kCannotOpen);
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) return open_error("cannot tell the file's size", Problem::kReadFailed);
  if (S_ISDIR(st.st_mode)) return open_error("is a folder, not a file", Problem::kIsFolder);
  if (static_cast<std::uint64_t>(st.st_size) > kMaxInputBytes) return too_large(static_cast<std::uint64_t>(st.st_size));
  const std::size_t want = static_cast<std::size_t>(st.st_size);
  std::uint8_t* const dst = room(want);
  if (dst == nullptr && want != 0) return open_error("not enough memory to read the file", Problem::kTooLarge);
  std::size_t done = 0;
  while (done < want) {
    const ssize_t n = ::read(fd, dst + done, want - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      return Diagnostic{fmt::format("read failed: {}", system_message(errno)), "open", done, 0, Problem::kReadFailed};
    if (n == 0) break;  // the file shrank while read
    done += static_cast<std::size_t>(n);
  }
  return done;
}

Result<Done> write_file_atomic(const fs::path& path, std::span<const std::uint8_t> bytes, Overwrite overwrite) {
  std::error_code ec;
  if (overwrite == Overwrite::kRefuse && fs::exists(path, ec))
    return write_error("output exists; pass --force to overwrite it", Problem::kOutputExists);
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  auto cannot_create = [&](int e) {
    return write_error(fmt::format("cannot create a file in {}: {}", path_utf8(folder), system_message(e)),
                       Problem::kCannotCreate);
  };
  // An unnamed file first (it cannot outlive the process); a named one where the filesystem
  // has no O_TMPFILE.
  fs::path tmp;
  int slot = -1;
  int fd = ::open(folder.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (fd < 0) {
    if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL && errno != ENOENT) return cannot_create(errno);
    if (errno == ENOENT && !fs::is_directory(folder, ec)) return cannot_create(ENOENT);
    tmp = temp_name(path);
    slot = register_temp(tmp.string());
    fd = ::open(tmp.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0666);
    if (fd < 0) {
      const int e = errno;
      unregister_temp(slot);
      return cannot_create(e);
    }
  }
  auto discard = [&] {
    ::close(fd);
    if (!tmp.empty()) ::unlink(tmp.c_str());
    unregister_temp(slot);
  };
  const std::size_t half = bytes.size() / 2;
  bool ok = write_all(fd, bytes.first(half));
  if (ok) stall_if_asked();
  ok = ok && write_all(fd, bytes.subspan(half)) && ::fsync(fd) == 0;
  if (!ok) {
    discard();
    return write_error("write failed (disk full?)", Problem::kWriteFailed);
  }
  int e = 0;
  if (tmp.empty()) {
    // Give the unnamed file its name: linkat fails on an existing name, so kRefuse holds even
    // against a file made since the check. For kAllow: a named link first, then rename over.
    const std::string self = fmt::format("/proc/self/fd/{}", fd);
    if (overwrite == Overwrite::kRefuse) {
      if (::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, path.c_str(), AT_SYMLINK_FOLLOW) != 0) e = errno;
    } else {
      tmp = temp_name(path);
      slot = register_temp(tmp.string());
      if (::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, tmp.c_str(), AT_SYMLINK_FOLLOW) != 0) {
        e = errno;
        tmp.clear();
      } else if (::rename(tmp.c_str(), path.c_str()) != 0) {
        e = errno;
      } else {
        tmp.clear();
      }
    }
  } else if (overwrite == Overwrite::kRefuse) {
    if (::link(tmp.c_str(), path.c_str()) != 0) e = errno;
  } else {
    if (::rename(tmp.c_str(), path.c_str()) != 0) e = errno;
    else tmp.clear();
  }
  discard();  // the named temporary, if one is left (after link(), the output keeps the data)
  if (e == EEXIST) return write_error("output exists; pass --force to overwrite it", Problem::kOutputExists);
  if (e != 0) return write_error(fmt::format("cannot rename into place: {}", system_message(e)), Problem::kCannotReplace);
  // The folder entry itself, so the new name survives a power cut.
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
  return Done{};
}

#endif


// ---- whole-file reads, both platforms --------------------------------------------------------

Result<std::vector<std::uint8_t>> read_file(const fs::path& path) {
  std::vector<std::uint8_t> bytes;
  auto got = read_whole(path, [&](std::size_t n) {
    bytes.resize(n);
    return bytes.data();
  });
  if (!got.ok()) return got.error();
  bytes.resize(got.value());
  return bytes;
}

namespace {
// Inputs from this size on get memory of their own, committed in one call: the pages are there
// before read() copies into them (no page fault per 4 KiB, which is most of the cost of reading
// a large file into a std::vector, with the zeroing the vector does first).
constexpr std::size_t kOwnPagesFrom = std::size_t{1} << 20;

std::uint8_t* allocate_pages(std::size_t n) {
#ifdef _WIN32
  return static_cast<std::uint8_t*>(VirtualAlloc(nullptr, n, MEM_COMMIT | MEM_RESERVE, PAGE_READWRITE));
#else
  void* p = mmap(nullptr, n, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
  return p == MAP_FAILED ? nullptr : static_cast<std::uint8_t*>(p);
#endif
}
void free_pages(std::uint8_t* p, std::size_t n) {
#ifdef _WIN32
  (void)n;
  VirtualFree(p, 0, MEM_RELEASE);
#else
  munmap(p, n);
#endif
}
}  // namespace

FileBytes::FileBytes(FileBytes&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      capacity_(std::exchange(other.capacity_, 0)),
      pages_(std::exchange(other.pages_, false)) {}

FileBytes& FileBytes::operator=(FileBytes&& other) noexcept {
  if (this != &other) {
    release();
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    capacity_ = std::exchange(other.capacity_, 0);
    pages_ = std::exchange(other.pages_, false);
  }
  return *this;
}

void FileBytes::release() {
  if (data_ == nullptr) return;
  if (pages_) {
    free_pages(data_, capacity_);
  } else {
    delete[] data_;
  }
  data_ = nullptr;
  size_ = capacity_ = 0;
}

#ifndef _WIN32
namespace {
// A mapped input that another program truncates while odoru reads it raises SIGBUS at the first
// page past the new end. That is not a crash of odoru's making, but it must not look like one:
// say what happened and exit with the failure status (nothing has been written by then; the
// outputs are written from memory after every input was read).
void input_truncated(int) {
  static const char kText[] =
      "odoru: an input file was cut short by another program while it was being read; nothing was written\n";
  (void)!::write(2, kText, sizeof kText - 1);
  _exit(1);
}

void catch_sigbus_once() {
  static const bool installed = [] {
    struct sigaction old {};
    if (sigaction(SIGBUS, nullptr, &old) == 0 && old.sa_handler == SIG_DFL) {
      struct sigaction sa {};
      sa.sa_handler = input_truncated;
      sigemptyset(&sa.sa_mask);
      sigaction(SIGBUS, &sa, nullptr);
    }
    return true;
  }();
  (void)installed;
}

// Maps a regular file of at least kOwnPagesFrom bytes read-only with every page present
// (MAP_POPULATE: one call instead of a fault per page, and no copy). Empty when it cannot.
std::optional<std::pair<std::uint8_t*, std::size_t>> try_map(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  struct stat st {};
  const bool fits = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) &&
                    static_cast<std::uint64_t>(st.st_size) >= kOwnPagesFrom &&
                    static_cast<std::uint64_t>(st.st_size) <= kMaxInputBytes;
  void* p = fits ? mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0)
                 : MAP_FAILED;
  ::close(fd);  // the mapping keeps the file
  if (p == MAP_FAILED) return std::nullopt;
  catch_sigbus_once();
  return std::pair{static_cast<std::uint8_t*>(p), static_cast<std::size_t>(st.st_size)};
}
}  // namespace
#endif

Result<FileBytes> load_file(const fs::path& path) {
#ifndef _WIN32
  if (auto mapped = try_map(path)) {
    FileBytes out;
    out.data_ = mapped->first;
    out.size_ = out.capacity_ = mapped->second;
    out.pages_ = true;  // released with munmap, as allocate_pages' are
    return out;
  }
#endif
  FileBytes out;
  auto got = read_whole(path, [&](std::size_t n) -> std::uint8_t* {
    if (n == 0) return nullptr;
    out.capacity_ = n;
    out.pages_ = n >= kOwnPagesFrom;
    out.data_ = out.pages_ ? allocate_pages(n) : new (std::nothrow) std::uint8_t[n];  // not zeroed
    if (out.data_ == nullptr) out.capacity_ = 0;
    return out.data_;  // nullptr: read_whole says there is not enough memory
  });
  if (!got.ok()) return got.error();
  out.size_ = got.value();
  return out;
}

}  // namespace odoru::formats
