// libFuzzer: the recording reader on arbitrary bytes (written to a file, as
// the reader takes paths). Every complete record must lie inside the file.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fgmcal/recording.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = "/dev/shm/fgmcal_fuzz_recording_" + std::to_string(::getpid()) + ".fgmrec";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  auto r = fgmcal::RecordingReader::open(path);
  if (!r.is_ok()) return 0;
  fgmcal::RecordingFrame fr;
  uint64_t end = fgmcal::kRecordingHeaderSize;
  while (r.value().next(&fr)) {
    if (fr.offset != end) std::abort();  // records are contiguous
    end = fr.offset + 18 + fr.topic.size() + fr.payload.size();
    if (end > size) std::abort();
  }
  if (r.value().torn_tail() != (end != size)) std::abort();  // a tail is reported iff bytes remain
  return 0;
}
