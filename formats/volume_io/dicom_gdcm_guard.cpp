#include "formats/volume_io/dicom_gdcm_guard.hpp"

#include <fcntl.h>
#include <gdcmDataSet.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmReader.h>
#include <gdcmTag.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "formats/volume_io/dicom_values.hpp"

namespace endoproto::dicom {

namespace fs = std::filesystem;

namespace {

// The GDCM calls the reader makes on one file, in the same order: the header up to the pixels,
// then, for an image (one frame or many), the decoded pixels. Failures GDCM reports are left to
// the real pass.
void exercise_gdcm(const fs::path& path, const ReadLimits& limits, GdcmCheck what) {
  try {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec || static_cast<std::int64_t>(size) > limits.max_bytes) return;
    gdcm::Reader header;
    header.SetFileName(path.c_str());
    if (!header.ReadUpToTag(kPixelData) || what == GdcmCheck::Headers) return;
    const gdcm::DataSet& ds = header.GetFile().GetDataSet();
    if (!ds.FindDataElement(kRows) || !ds.FindDataElement(kColumns)) return;
    gdcm::ImageReader reader;
    reader.SetFileName(path.c_str());
    if (!reader.Read()) return;
    const gdcm::Image& image = reader.GetImage();
    const unsigned long bytes = image.GetBufferLength();
    const unsigned* dims = image.GetDimensions();
    const std::int64_t voxels = std::int64_t(dims[0]) * dims[1] * (image.GetNumberOfDimensions() > 2 ? dims[2] : 1);
    if (image.GetNumberOfDimensions() < 2 || image.GetNumberOfDimensions() > 3 || bytes == 0 ||
        static_cast<std::int64_t>(bytes) > limits.max_bytes || voxels > limits.max_voxels)
      return;
    // Native pixels shorter than the header says are refused by the real pass before decoding.
    if (!image.GetTransferSyntax().IsEncapsulated()) {
      const gdcm::ByteValue* bv = image.GetDataElement().GetByteValue();
      if (!bv || bv->GetLength() < bytes) return;
    }
    std::vector<char> buffer(bytes);
    image.GetBuffer(buffer.data());
  } catch (...) {
  }
}

}  // namespace

// The child only calls GDCM and _exit, which stays safe in a multi-threaded parent with glibc's
// fork-aware malloc.
void check_gdcm_survives(const std::vector<fs::path>& files, const ReadLimits& limits, GdcmCheck what) {
  if (files.empty()) return;
  int fds[2];
  if (::pipe(fds) != 0) fail(files[0].parent_path().string(), "", "cannot create a pipe to check the files");
  std::fflush(nullptr);  // else the child could emit a second copy of buffered output
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    fail(files[0].parent_path().string(), "", "cannot fork to check the files");
  }
  if (pid == 0) {
    ::close(fds[0]);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) ::dup2(null_fd, 2);  // GDCM's warnings are printed once, by the real pass
    for (std::uint32_t n = 0; n < files.size(); ++n) {
      if (::write(fds[1], &n, sizeof n) != sizeof n) ::_exit(2);
      exercise_gdcm(files[n], limits, what);
    }
    const std::uint32_t done = 0xffffffffu;
    if (::write(fds[1], &done, sizeof done) != sizeof done) ::_exit(2);
    ::_exit(0);
  }
  ::close(fds[1]);
  constexpr int kTimeoutMs = 120000;  // per file; a decode of one slice takes milliseconds
  std::int64_t current = -1;
  bool finished = false, timed_out = false;
  for (;;) {
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, kTimeoutMs);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) {
      timed_out = true;
      break;
    }
    std::uint32_t n;
    const ssize_t got = ::read(fds[0], &n, sizeof n);
    if (got < 0 && errno == EINTR) continue;
    if (got != static_cast<ssize_t>(sizeof n)) break;
    if (n == 0xffffffffu) {
      finished = true;
      break;
    }
    current = n;
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (finished && WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  if (current < 0) fail(files[0].parent_path().string(), "", "the DICOM check process failed to start");
  const std::string culprit = files[static_cast<size_t>(current)].string();
  if (timed_out) fail(culprit, "DataSet", "GDCM did not finish parsing it (corrupt DICOM?)");
  fail(culprit, "DataSet",
       WIFSIGNALED(status) ? "GDCM aborts while parsing it (truncated or corrupt DICOM)"
                           : "the DICOM check process stopped unexpectedly on it");
}

}  // namespace endoproto::dicom
