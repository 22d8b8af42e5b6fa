// A program for tests/sanitizer/check.sh: LineReaders of fast-cpp-csv-parser built with
// csv_line_buffer.cc under AddressSanitizer.
//   line_reader_use reuse      two readers in turn share one buffer; prints "reused"
//   line_reader_use nested     two readers alive at once get two buffers; prints "apart"
//   line_reader_use dangling   reads a line after its reader is gone: ASan must report it
//   line_reader_use stale      a shorter input after a longer one reads as from a fresh
//                              buffer; prints "fresh"
#include <limits>

#include <libfccp/csv.h>

#include <cstdio>
#include <cstring>
#include <string>

int main(int argc, char** argv) {
  const std::string text = "curve,slip,kappa_prime\na,0.1,0.2\n";
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "reuse" || mode == "nested") {
    const char* first = nullptr;
    const char* second = nullptr;
    {
      io::LineReader a("a.csv", text.data(), text.data() + text.size());
      first = a.next_line();
      if (mode == "nested") {
        io::LineReader b("b.csv", text.data(), text.data() + text.size());
        second = b.next_line();
        std::printf("%s\n", first != second && std::strcmp(first, second) == 0 ? "apart" : "shared");
        return 0;
      }
    }
    io::LineReader b("b.csv", text.data(), text.data() + text.size());
    second = b.next_line();
    std::printf("%s\n", first == second ? "reused" : "not reused");
    return 0;
  }
  if (mode == "stale") {
    // The first reader stops after its first line (as a dialect sniffer does), leaving its
    // second line's '\n' at the index where the shorter input ends without one.
    const std::string longer = "01\n3456789012\n", shorter = "0123456789012";
    {
      io::LineReader a("a.csv", longer.data(), longer.data() + longer.size());
      a.next_line();
    }
    io::LineReader b("b.csv", shorter.data(), shorter.data() + shorter.size());
    int lines = 0;
    while (b.next_line() != nullptr && lines < 3) ++lines;
    std::printf("%s\n", lines == 1 ? "fresh" : "stale");
    return 0;
  }
  if (mode == "dangling") {
    const char* line = nullptr;
    {
      io::LineReader a("a.csv", text.data(), text.data() + text.size());
      a.next_line();
      line = a.next_line();  // "a,0.1,0.2", inside the reader's buffer
    }
    std::printf("%zu\n", std::strlen(line));  // the reader has given its buffer back
    return 0;
  }
  return 2;
}
