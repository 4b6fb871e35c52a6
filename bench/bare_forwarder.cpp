// bare-forwarder: the fair baseline for fgmcald's cost per sample (issue 10).
// A SUB -> PUB loop on the same sockets and options as the daemon: it
// receives each raw frame, reads only what it must from the payload (the
// sequence number, for fgm-bench's latency mode, and the sample count) and
// publishes a message of the size the calibrated SslFrame would have:
// a valid SslFrame with `sequence` set and the rest an unknown bytes field.
// No decode of the counts, no ring, no second thread, no calibration.
// usage: bare-forwarder --input EP --output EP   (binds input, binds output; SIGTERM stops)
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/wire_format_lite.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstring>
#include <vector>
#include <zmq.hpp>

#include "fgmcal/exit_codes.h"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) {
  g_stop.store(true);
}

size_t varint_size(uint64_t v) {
  size_t n = 1;
  while (v >= 0x80) {
    v >>= 7;
    ++n;
  }
  return n;
}

// Reads the sequence (field 3) and the b1 length (field 11) of a RawFrame
// without copying anything; false if the payload is not a RawFrame.
bool scan(const void* data, size_t size, uint64_t* seq, uint32_t* samples) {
  using google::protobuf::internal::WireFormatLite;
  google::protobuf::io::CodedInputStream in(static_cast<const uint8_t*>(data), static_cast<int>(size));
  *seq = 0;
  *samples = 0;
  while (const uint32_t tag = in.ReadTag()) {
    const int field = WireFormatLite::GetTagFieldNumber(tag);
    if (field == 3) {
      if (!in.ReadVarint64(seq)) return false;
    } else if (field == 11 && WireFormatLite::GetTagWireType(tag) == WireFormatLite::WIRETYPE_LENGTH_DELIMITED) {
      uint32_t len = 0;
      if (!in.ReadVarint32(&len)) return false;
      *samples = len / 4;
      return true;  // the counts follow; nothing more is needed
    } else if (!WireFormatLite::SkipField(&in, tag)) {
      return false;
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bare-forwarder: SUB->PUB baseline moving fgmcald's bytes, nothing else"};
  std::string input, output;
  int hwm = 1000;
  app.add_option("--input", input, "Input endpoint (binds)")->required();
  app.add_option("--output", output, "Output endpoint (binds)")->required();
  app.add_option("--hwm", hwm, "High-water marks (as fgmcald's default)");
  FGMCAL_CLI_PARSE(app, argc, argv);
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  zmq::context_t ctx(1);
  zmq::socket_t sub(ctx, zmq::socket_type::sub), pub(ctx, zmq::socket_type::pub);
  sub.set(zmq::sockopt::subscribe, "");
  sub.set(zmq::sockopt::rcvhwm, hwm);
  sub.bind(input);
  pub.set(zmq::sockopt::sndhwm, hwm);
  pub.set(zmq::sockopt::xpub_nodrop, 1);
  pub.set(zmq::sockopt::linger, 5000);
  pub.bind(output);
  std::vector<uint8_t> buf(1 << 20);
  zmq::message_t topic, payload;
  while (!g_stop.load()) {
    zmq::pollitem_t it{sub.handle(), 0, ZMQ_POLLIN, 0};
    if (zmq::poll(&it, 1, std::chrono::milliseconds(100)) <= 0) continue;
    if (!sub.recv(topic, zmq::recv_flags::dontwait)) continue;
    const bool two = topic.more();
    if (two && !sub.recv(payload, zmq::recv_flags::dontwait)) continue;
    zmq::message_t& p = two ? payload : topic;
    uint64_t seq = 0;
    uint32_t n = 0;
    if (!scan(p.data(), p.size(), &seq, &n)) continue;
    // The SslFrame's size: three packed double arrays plus ~100 bytes of metadata.
    const size_t vec = static_cast<size_t>(n) * 8;
    const size_t target = 3 * (1 + varint_size(vec) + vec) + 100;
    if (target + 16 > buf.size()) buf.resize(target + 16);
    uint8_t* o = buf.data();
    *o++ = 0x18;  // field 3, varint: sequence
    o = google::protobuf::io::CodedOutputStream::WriteVarint64ToArray(seq, o);
    const size_t used = static_cast<size_t>(o - buf.data());
    const size_t pad = target > used + 4 ? target - used - 4 : 0;
    *o++ = 0xfa;  // field 999, length-delimited (unknown to SslFrame readers: skipped)
    *o++ = 0x3e;
    o = google::protobuf::io::CodedOutputStream::WriteVarint32ToArray(static_cast<uint32_t>(pad), o);
    o += pad;  // the bytes' content does not matter
    const size_t size = static_cast<size_t>(o - buf.data());
    while (!g_stop.load()) {
      if (pub.send(zmq::buffer(static_cast<const char*>(topic.data()), two ? topic.size() : 0),
                   zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
        pub.send(zmq::buffer(buf.data(), size), zmq::send_flags::none);
        break;
      }
      zmq::pollitem_t out{pub.handle(), 0, ZMQ_POLLOUT, 0};
      zmq::poll(&out, 1, std::chrono::milliseconds(10));
    }
  }
  return 0;
}
