// The protocol-buffer encoding under the ONNX export (io/src/protobuf_wire.cpp)
// against the encodings worked out by hand in the format's own documentation
// ("Encoding", protobuf.dev: 150 as field 1 is 08 96 01, "testing" as field 2
// is 12 07 74 65 73 74 69 6e 67, the packed 3, 270, 86942 as field 4 is
// 22 06 03 8e 02 9e a7 05), and the reader's refusals of malformed bytes.
// onnx.checker and onnxruntime check whole models (ctest onnx_export).
#include <catch2/catch.hpp>
#include <string>

#include "../io/src/onnx_graph.hpp"
#include "../io/src/protobuf_wire.hpp"
#include "calib/error.hpp"

namespace {

using calib::io::protobuf::ReadFields;
using calib::io::protobuf::WireType;
using calib::io::protobuf::Writer;

std::string Bytes(std::initializer_list<int> values) {
  std::string out;
  for (int v : values) out += static_cast<char>(v);
  return out;
}

int ExitOf(const std::string& bytes) {
  try {
    (void)ReadFields(bytes, "model.onnx");
  } catch (const calib::Error& e) {
    CHECK(std::string(e.what()).find("model.onnx: not a protocol-buffer message") == 0);
    return e.exit_status();
  }
  return 0;
}

}  // namespace

TEST_CASE("onnx wire: fields are encoded as the protobuf documentation's examples", "[onnx]") {
  Writer w;
  w.Varint(1, 150);
  CHECK(w.bytes() == Bytes({0x08, 0x96, 0x01}));
  Writer s;
  s.Bytes(2, "testing");
  CHECK(s.bytes() == Bytes({0x12, 0x07, 0x74, 0x65, 0x73, 0x74, 0x69, 0x6e, 0x67}));
  Writer p;
  p.PackedInts(4, {3, 270, 86942});
  CHECK(p.bytes() == Bytes({0x22, 0x06, 0x03, 0x8e, 0x02, 0x9e, 0xa7, 0x05}));
  // A float is fixed32, little-endian IEEE: 1.0f is 0x3f800000; field 2 -> tag 0x15.
  Writer f;
  f.Float(2, 1.0f);
  CHECK(f.bytes() == Bytes({0x15, 0x00, 0x00, 0x80, 0x3f}));
  // -1 as int64 is ten bytes of varint (two's complement, 64 bits).
  Writer n;
  n.Int(1, -1);
  CHECK(n.bytes() == Bytes({0x08, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01}));
  // A nested message is a length-delimited field holding its bytes.
  Writer outer;
  outer.Message(3, w);
  CHECK(outer.bytes() == Bytes({0x1a, 0x03, 0x08, 0x96, 0x01}));
}

TEST_CASE("onnx wire: the reader gives back each field and its encoding", "[onnx]") {
  Writer w;
  w.Varint(1, 150);
  w.Bytes(2, "testing");
  w.PackedInts(4, {3, 270, 86942});
  w.Int(5, -1);
  const auto fields = ReadFields(w.bytes(), "m");
  REQUIRE(fields.size() == 4);
  CHECK(fields[0].number == 1);
  CHECK(fields[0].type == WireType::kVarint);
  CHECK(fields[0].value == 150);
  CHECK(fields[0].encoded == Bytes({0x08, 0x96, 0x01}));
  CHECK(fields[1].payload == "testing");
  CHECK(calib::io::protobuf::ReadPackedVarints(fields[2], "m") == std::vector<std::uint64_t>{3, 270, 86942});
  CHECK(fields[3].value == ~std::uint64_t{0});
  std::string concatenated;
  for (const auto& f : fields) concatenated += std::string(f.encoded);
  CHECK(concatenated == w.bytes());
}

TEST_CASE("onnx wire: malformed bytes are invalid data, never a crash", "[onnx]") {
  CHECK(ExitOf(Bytes({0x08, 0x96})) == 3);              // a varint cut short
  CHECK(ExitOf(Bytes({0x12, 0x07, 0x74})) == 3);        // a length past the end
  CHECK(ExitOf(Bytes({0x15, 0x00, 0x00})) == 3);        // a fixed32 cut short
  CHECK(ExitOf(Bytes({0x0b})) == 3);                    // wire type 3: a group
  CHECK(ExitOf(Bytes({0x00, 0x01})) == 3);              // field number 0
  CHECK(ExitOf(Bytes({0x08, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x02})) == 3);  // > 64 bits
  CHECK(ExitOf(std::string(11, '\xff')) == 3);          // a tag longer than ten bytes
  CHECK(ExitOf("") == 0);                               // an empty message is valid
}

TEST_CASE("onnx wire: a graph's constants are deduplicated and typed by the compute type", "[onnx]") {
  using calib::io::onnx::ElemType;
  calib::io::onnx::Graph g("calib/", ElemType::kFloat);
  const std::string a = g.Real(0.5), b = g.Real(0.5), c = g.Real(0.25);
  CHECK(a == b);
  CHECK(a != c);
  REQUIRE(g.initializers().size() == 2);
  CHECK(g.initializers()[0].raw == Bytes({0x00, 0x00, 0x00, 0x3f}));  // 0.5f
  calib::io::onnx::Graph d("calib/", ElemType::kDouble);
  (void)d.Real(0.5);
  CHECK(d.initializers()[0].raw == Bytes({0, 0, 0, 0, 0, 0, 0xe0, 0x3f}));  // 0.5 as a double
  CHECK(g.Op("Add", {a, c}) == "calib/Add_0");
  CHECK(g.nodes()[0].name == "calib/node_0");
}
