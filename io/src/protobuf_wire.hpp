// The protocol-buffer wire format (varints, fixed 32/64-bit values and
// length-delimited fields), as much of it as an ONNX model needs: a writer
// that appends fields to a byte string, and a reader that splits a message
// into its fields without interpreting them, so that fields calib does not
// know are carried over byte for byte. Messages are merged by concatenation,
// as the format defines; nothing here knows ONNX.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace calib::io::protobuf {

enum class WireType : std::uint8_t { kVarint = 0, kFixed64 = 1, kBytes = 2, kFixed32 = 5 };

// Appends fields to a message's bytes.
class Writer {
 public:
  void Varint(int field, std::uint64_t value);
  void Int(int field, std::int64_t value) { Varint(field, static_cast<std::uint64_t>(value)); }
  void Bytes(int field, std::string_view bytes);
  void Message(int field, const Writer& message) { Bytes(field, message.bytes_); }
  void Float(int field, float value);
  void PackedInts(int field, const std::vector<std::int64_t>& values);
  // A field read by Reader, copied unchanged.
  void Raw(std::string_view encoded_field) { bytes_.append(encoded_field); }

  const std::string& bytes() const { return bytes_; }

 private:
  void Tag(int field, WireType type);
  void RawVarint(std::uint64_t value);
  std::string bytes_;
};

// One field of a message as read: its number and type, its value (varint and
// fixed types) or payload (length-delimited), and its whole encoding.
struct Field {
  int number = 0;
  WireType type = WireType::kVarint;
  std::uint64_t value = 0;
  std::string_view payload;
  std::string_view encoded;
};

// The fields of `message` in order. Throws calib::Error (kInvalidData) naming
// `what` where the bytes are not a well-formed message: a truncated field, a
// varint longer than ten bytes, a length past the end, a field number 0 or a
// group (wire types 3 and 4, which ONNX never uses).
std::vector<Field> ReadFields(std::string_view message, const std::string& what);

// The varints of a packed repeated field (or a single varint field).
std::vector<std::uint64_t> ReadPackedVarints(const Field& f, const std::string& what);

}  // namespace calib::io::protobuf
