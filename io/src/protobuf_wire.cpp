#include "protobuf_wire.hpp"

#include <cstring>

#include "calib/error.hpp"

namespace calib::io::protobuf {

void Writer::RawVarint(std::uint64_t value) {
  while (value >= 0x80) {
    bytes_ += static_cast<char>((value & 0x7f) | 0x80);
    value >>= 7;
  }
  bytes_ += static_cast<char>(value);
}

void Writer::Tag(int field, WireType type) {
  RawVarint((static_cast<std::uint64_t>(field) << 3) | static_cast<std::uint64_t>(type));
}

void Writer::Varint(int field, std::uint64_t value) {
  Tag(field, WireType::kVarint);
  RawVarint(value);
}

void Writer::Bytes(int field, std::string_view bytes) {
  Tag(field, WireType::kBytes);
  RawVarint(bytes.size());
  bytes_.append(bytes);
}

void Writer::Float(int field, float value) {
  Tag(field, WireType::kFixed32);
  unsigned char le[4];
  std::uint32_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  for (int k = 0; k < 4; ++k) le[k] = static_cast<unsigned char>(bits >> (8 * k));
  bytes_.append(reinterpret_cast<const char*>(le), 4);
}

void Writer::PackedInts(int field, const std::vector<std::int64_t>& values) {
  Writer packed;
  for (std::int64_t v : values) packed.RawVarint(static_cast<std::uint64_t>(v));
  Bytes(field, packed.bytes_);
}

namespace {

[[noreturn]] void Malformed(const std::string& what, size_t offset, const char* rule) {
  ThrowInvalidData(what + ": not a protocol-buffer message at byte " + std::to_string(offset) +
                   ": " + rule + "; the file is damaged or not an ONNX model");
}

// Reads a varint at `pos` of `bytes`, advancing pos.
std::uint64_t ReadVarint(std::string_view bytes, size_t& pos, const std::string& what,
                         size_t base) {
  std::uint64_t value = 0;
  for (int shift = 0; shift < 70; shift += 7) {
    if (pos >= bytes.size()) Malformed(what, base + pos, "a varint runs past the end");
    const auto byte = static_cast<unsigned char>(bytes[pos++]);
    if (shift == 63 && byte > 1) Malformed(what, base + pos - 1, "a varint exceeds 64 bits");
    value |= static_cast<std::uint64_t>(byte & 0x7f) << shift;
    if (!(byte & 0x80)) return value;
  }
  Malformed(what, base + pos, "a varint is longer than ten bytes");
}

}  // namespace

std::vector<Field> ReadFields(std::string_view message, const std::string& what) {
  std::vector<Field> fields;
  size_t pos = 0;
  while (pos < message.size()) {
    const size_t start = pos;
    const std::uint64_t tag = ReadVarint(message, pos, what, 0);
    Field f;
    const std::uint64_t number = tag >> 3;
    if (number == 0 || number > 536870911) Malformed(what, start, "a field number is out of range");
    f.number = static_cast<int>(number);
    switch (tag & 7) {
      case 0:
        f.type = WireType::kVarint;
        f.value = ReadVarint(message, pos, what, 0);
        break;
      case 1:
      case 5: {
        const size_t width = (tag & 7) == 1 ? 8 : 4;
        f.type = (tag & 7) == 1 ? WireType::kFixed64 : WireType::kFixed32;
        if (message.size() - pos < width) Malformed(what, pos, "a fixed-width value runs past the end");
        for (size_t k = 0; k < width; ++k)
          f.value |= static_cast<std::uint64_t>(static_cast<unsigned char>(message[pos + k])) << (8 * k);
        pos += width;
        break;
      }
      case 2: {
        f.type = WireType::kBytes;
        const std::uint64_t length = ReadVarint(message, pos, what, 0);
        if (length > message.size() - pos) Malformed(what, pos, "a length runs past the end");
        f.payload = message.substr(pos, static_cast<size_t>(length));
        pos += static_cast<size_t>(length);
        break;
      }
      default: Malformed(what, start, "a field has a group or unknown wire type");
    }
    f.encoded = message.substr(start, pos - start);
    fields.push_back(f);
  }
  return fields;
}

std::vector<std::uint64_t> ReadPackedVarints(const Field& f, const std::string& what) {
  if (f.type == WireType::kVarint) return {f.value};
  if (f.type != WireType::kBytes) Malformed(what, 0, "a repeated integer field has a fixed width");
  std::vector<std::uint64_t> out;
  size_t pos = 0;
  while (pos < f.payload.size()) out.push_back(ReadVarint(f.payload, pos, what, 0));
  return out;
}

}  // namespace calib::io::protobuf
