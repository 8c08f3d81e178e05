#pragma once
// An OpenIGTLink TDATA client built on libOpenIGTLink alone (not on osteon): shared by the
// output's tests and the end-to-end test of `osteon run`.
#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlTrackingDataMessage.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace osteon::test::igtl_client {

struct Element {
  std::string name;
  float m[4][4];
};
struct Tdata {
  std::string device;
  std::vector<Element> elements;
  std::int64_t wall_ns = 0;  // the message's time stamp (osteon: the cycle's wall-clock time)
};

class IgtlReader {
 public:
  explicit IgtlReader(std::uint16_t port) : socket_(igtl::ClientSocket::New()) {
    connected_ = socket_->ConnectToServer("127.0.0.1", port) == 0;
    socket_->SetReceiveTimeout(30'000);  // ms, generous: sanitizers, emulation
  }
  ~IgtlReader() { close(); }
  bool connected() const { return connected_; }
  void close() {
    if (connected_) socket_->CloseSocket();
    connected_ = false;
  }
  // The next TDATA message (other types are skipped); false on timeout or a broken stream.
  bool next(Tdata& out) {
    for (;;) {
      igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
      header->InitPack();
      const int r = socket_->Receive(header->GetPackPointer(), header->GetPackSize());
      if (r != header->GetPackSize()) return false;
      header->Unpack();
      if (std::strcmp(header->GetDeviceType(), "TDATA") != 0) {
        socket_->Skip(header->GetBodySizeToRead(), 0);
        continue;
      }
      igtl::TrackingDataMessage::Pointer msg = igtl::TrackingDataMessage::New();
      msg->SetMessageHeader(header);
      msg->AllocatePack();
      if (socket_->Receive(msg->GetPackBodyPointer(), msg->GetPackBodySize()) != msg->GetPackBodySize()) return false;
      if ((msg->Unpack(1) & igtl::MessageHeader::UNPACK_BODY) == 0) return false;  // CRC checked
      out.device = msg->GetDeviceName();
      {
        igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
        msg->GetTimeStamp(ts);
        unsigned int sec = 0, nsec = 0;
        ts->GetTimeStamp(&sec, &nsec);
        out.wall_ns = static_cast<std::int64_t>(sec) * 1'000'000'000 + nsec;
      }
      out.elements.clear();
      for (int i = 0; i < msg->GetNumberOfTrackingDataElements(); ++i) {
        igtl::TrackingDataElement::Pointer e;
        msg->GetTrackingDataElement(i, e);
        Element el;
        el.name = e->GetName();
        igtl::Matrix4x4 m;
        e->GetMatrix(m);
        std::memcpy(el.m, m, sizeof m);
        out.elements.push_back(el);
      }
      return true;
    }
  }

 private:
  igtl::ClientSocket::Pointer socket_;
  bool connected_ = false;
};

}  // namespace osteon::test::igtl_client
