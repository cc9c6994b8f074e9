// Writes the generated blocks of the C header cpp/include/flexjoint/c/flexjoint.h from the lists
// cpp/include/flexjoint/{status,kinds,flags,config_keys,outputs,presets}.def, so that the header stays a
// readable, self-contained C99 file (the ABI test keeps a copy of it) while every enum, every
// fj_config member and every output signal is written once, in its list.
//
//   fj_gen_header --check HEADER   exit 1 (and say how to regenerate) if a block is stale
//   fj_gen_header --write HEADER   rewrite the blocks in place
//   fj_gen_header --print          the blocks on stdout
//
// A block is the text between "/* <<< generated: NAME */" and "/* >>> generated: NAME */". The
// preprocessor reads the lists, so there is no parser to drift from the C and C++ that use them.
#include <cctype>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "flexjoint/config_keys.def"
#include "flexjoint/flags.def"
#include "flexjoint/kinds.def"
#include "flexjoint/outputs.def"
#include "flexjoint/presets.def"
#include "flexjoint/status.def"

namespace {

std::string comment(const std::string& text) { return "/**< " + text + " */"; }

std::string block_status() {
  std::ostringstream o;
  o << "enum fj_status {\n";
#define FJ_X(C, name, value, message, doc) o << "    FJ_" #C " = " << (value) << ",  " << comment(doc) << "\n";
  FJ_STATUS_LIST(FJ_X)
#undef FJ_X
  o << "};\n";
  return o.str();
}

std::string block_kinds() {
  std::ostringstream o;
#define FJ_X(C, name, text, value, doc) \
  o << "    " << prefix << #C " = " << (value) << ",  " << comment("\"" text "\": " doc) << "\n";
  const char* prefix = "FJ_CONTROLLER_";
  o << "/** controller.kind */\nenum fj_controller_kind {\n";
  FJ_CONTROLLER_KIND_LIST(FJ_X)
  o << "};\n";
  prefix = "FJ_DISTURBANCE_";
  o << "/** disturbance.kind: d(t) enters the motor equation, J q2'' + K (q2 - q1) + d = u. */\n"
       "enum fj_disturbance_kind {\n";
  FJ_DISTURBANCE_KIND_LIST(FJ_X)
  o << "};\n";
  prefix = "FJ_KFILTER_INIT_";
  o << "/** controller.kfilter_init */\nenum fj_kfilter_init {\n";
  FJ_KFILTER_INIT_LIST(FJ_X)
  o << "};\n";
  prefix = "FJ_DOB_SENSOR_";
  o << "/** controller.dob.sensor */\nenum fj_dob_sensor {\n";
  FJ_DOB_SENSOR_LIST(FJ_X)
  o << "};\n";
  prefix = "FJ_PLANT_SENSORS_";
  o << "/** plant.sensors */\nenum fj_plant_sensors {\n";
  FJ_PLANT_SENSORS_LIST(FJ_X)
  o << "};\n";
  prefix = "FJ_REFERENCE_";
  o << "/** reference.kind */\nenum fj_reference_kind {\n";
  FJ_REFERENCE_KIND_LIST(FJ_X)
  o << "};\n";
  prefix = "FJ_TRAJ_FEASIBILITY_";
  o << "/** reference.feasibility and fj_traj_spec.feasibility */\nenum fj_traj_feasibility {\n";
  FJ_TRAJ_FEASIBILITY_LIST(FJ_X)
  o << "};\n";
#undef FJ_X
  return o.str();
}

std::string block_flags() {
  std::ostringstream o;
#define FJ_X(C, name, bit, doc) o << "#define FJ_FLAG_" #C " " << (bit) << "  " << comment(doc) << "\n";
  FJ_FLAG_LIST(FJ_X)
#undef FJ_X
  return o.str();
}

// The enum type named by a list of kinds.def, for the member comment.
std::string enum_of(const char* list) {
  const std::string s = list;
  if (s == "FJ_CONTROLLER_KIND_LIST") return "enum fj_controller_kind";
  if (s == "FJ_DISTURBANCE_KIND_LIST") return "enum fj_disturbance_kind";
  if (s == "FJ_KFILTER_INIT_LIST") return "enum fj_kfilter_init";
  if (s == "FJ_DOB_SENSOR_LIST") return "enum fj_dob_sensor";
  if (s == "FJ_PLANT_SENSORS_LIST") return "enum fj_plant_sensors";
  if (s == "FJ_REFERENCE_KIND_LIST") return "enum fj_reference_kind";
  if (s == "FJ_TRAJ_FEASIBILITY_LIST") return "enum fj_traj_feasibility";
  std::cerr << "gen_header: no C enum for the choices " << s << " (add it to block_kinds and enum_of)\n";
  std::exit(2);
}

std::string dims(const char* n) { return std::strcmp(n, "1") == 0 ? "" : std::string("[") + n + "]"; }

std::string describe(const char* path, const char* unit, const char* range, const char* doc,
                     const std::string& extra = "") {
  std::string s = path;
  if (*unit) s += std::string(" [") + unit + "]";
  s += std::string(" (") + range + "): " + doc;
  if (!extra.empty()) s += "; " + extra;
  return s;
}

std::string block_config() {
  std::ostringstream o;
  auto member = [&](const std::string& decl, const std::string& text) {
    o << "    " << decl << ";  " << comment(text) << "\n";
  };
#define FJ_ROW_DOUBLE(path, m, n, unit, range, doc, aux) \
  member("double " #m + dims(#n), describe(path, unit, range, doc));
#define FJ_ROW_OPTIONAL(path, m, n, unit, range, doc, aux) \
  member("double " #m, describe(path, unit, range, doc, "INFINITY: none"));
#define FJ_ROW_INT32(path, m, n, unit, range, doc, aux) member("int32_t " #m, describe(path, unit, range, doc));
#define FJ_ROW_UINT64(path, m, n, unit, range, doc, aux) member("uint64_t " #m, describe(path, unit, range, doc));
#define FJ_ROW_ENUM(path, m, n, unit, range, doc, aux) \
  member("int32_t " #m, describe(path, unit, range, doc, enum_of(#aux)));
#define FJ_ROW_COUNT(path, m, n, unit, range, doc, aux) member("int32_t " #m, describe(path, unit, range, doc));
#define FJ_ROW_LIST(path, m, n, unit, range, doc, aux) \
  member("double " #m + dims(#n), describe(path, unit, range, doc, "the first " #aux " used"));
#define FJ_ROW_PAIRS(path, m, n, unit, range, doc, aux) \
  member("double " #m "[" #n "][2]", describe(path, unit, range, doc, "[i][0] lo, [i][1] hi; -INFINITY, INFINITY: none"));
#define FJ_ROW_RANGES(path, m, n, unit, range, doc, aux) \
  member("double " #m "[" #n "][2]", describe(path, unit, range, doc, "[I, J, K, Mgl][lo, hi]; NaN: none"));
#define FJ_ROW_CHANGES(path, m, n, unit, range, doc, aux) \
  member("fj_plant_change " #m "[" #n "]", describe(path, unit, range, doc, "the first " #aux " used"));
#define FJ_ROW_HOST_DOUBLE(path, m, n, unit, range, doc, aux)
#define FJ_ROW_HOST_INT(path, m, n, unit, range, doc, aux)
#define FJ_X(type, path, m, n, acc, aux, unit, range, use, minor, doc) FJ_ROW_##type(path, m, n, unit, range, doc, aux)
  FJ_CONFIG_KEY_LIST(FJ_X)
#undef FJ_X
  return o.str();
}

std::string block_presets() {
  std::ostringstream o;
  o << "enum fj_preset {\n";
#define FJ_X(C, name, value, file, doc) \
  o << "    FJ_PRESET_" #C " = " << (value) << ",  " << comment("\"" #name "\": " doc) << "\n";
  FJ_PRESET_LIST(FJ_X)
#undef FJ_X
  o << "};\n";
  return o.str();
}

std::string ctype(const char* t) { return std::strcmp(t, "int32_t") == 0 ? "int32_t" : "double"; }

std::string block_sample() {
  std::ostringstream o;
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc)                                          \
  if (in_sample)                                                                                          \
    o << "    " << ctype(#type) << " " #name << dims(#cols) << ";  "                                      \
      << comment(std::string(*unit ? "[" unit "] " : "") + doc) << "\n";
  FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
  return o.str();
}

std::string block_run_buffers() {
  std::ostringstream o;
#define FJ_X(name, type, cols, fill, in_sample, estimate, unit, minor, doc)                                     \
  o << "    " << ctype(#type) << "* " #name "; size_t " #name "_len;  "                              \
    << comment(std::string(std::strcmp(#cols, "1") ? #cols " n values" : "n values") + ": " doc) << "\n";
  FJ_SIM_OUTPUT_LIST(FJ_X)
#undef FJ_X
  return o.str();
}

std::string block_ctrl_output() {
  std::ostringstream o;
#define FJ_X(name, type, cols, diagnostic, unit, minor, doc)                                                \
  o << "    " << ctype(#type) << " " #name << dims(#cols) << ";  "                                         \
    << comment(std::string(*unit ? "[" unit "] " : "") + doc) << "\n";
  FJ_CTRL_OUTPUT_LIST(FJ_X)
#undef FJ_X
  return o.str();
}

const std::vector<std::pair<std::string, std::string>>& blocks() {
  static const std::vector<std::pair<std::string, std::string>> b = {
      {"status", block_status()},       {"flags", block_flags()},           {"kinds", block_kinds()},
      {"config", block_config()},       {"presets", block_presets()},       {"sample", block_sample()},
      {"run_buffers", block_run_buffers()}, {"ctrl_output", block_ctrl_output()}};
  return b;
}

// The header with every block replaced; false if a marker is missing.
bool regenerate(const std::string& in, std::string* out, std::string* why) {
  std::string s = in;
  for (const auto& [name, text] : blocks()) {
    const std::string open = "/* <<< generated: " + name + " */\n";
    const std::string close = "/* >>> generated: " + name + " */";
    const size_t a = s.find(open);
    const size_t b = a == std::string::npos ? a : s.find(close, a);
    if (a == std::string::npos || b == std::string::npos) {
      *why = "markers of block '" + name + "' not found";
      return false;
    }
    s.replace(a + open.size(), b - a - open.size(), text);
  }
  *out = s;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "--print") {
    for (const auto& [name, text] : blocks()) std::cout << "/* " << name << " */\n" << text;
    return 0;
  }
  if ((mode != "--check" && mode != "--write") || argc != 3) {
    std::cerr << "usage: fj_gen_header --check|--write HEADER | --print\n";
    return 2;
  }
  std::ifstream f(argv[2], std::ios::binary);
  if (!f) {
    std::cerr << "fj_gen_header: cannot read " << argv[2] << "\n";
    return 2;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string old = ss.str();
  std::string fresh, why;
  if (!regenerate(old, &fresh, &why)) {
    std::cerr << "fj_gen_header: " << argv[2] << ": " << why << "\n";
    return 2;
  }
  if (mode == "--check") {
    if (fresh == old) return 0;
    std::cerr << "fj_gen_header: the generated blocks of " << argv[2]
              << " are stale (a .def list changed). Regenerate: cmake --build BUILD --target fj_regenerate_header "
                 "(or BUILD/cpp/tools/fj_gen_header --write "
              << argv[2] << ")\n";
    return 1;
  }
  if (fresh != old) {
    std::ofstream w(argv[2], std::ios::binary | std::ios::trunc);
    w << fresh;
    if (!w) {
      std::cerr << "fj_gen_header: cannot write " << argv[2] << "\n";
      return 2;
    }
  }
  return 0;
}
