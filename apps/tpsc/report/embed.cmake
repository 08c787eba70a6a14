# Writes OUT, a C++ file defining tpsc::cli::report_assets::{kTemplate,kStyle,kScript} from the
# page's template, style and script (run at build time: cmake -DOUT=... -DDIR=... -P embed.cmake).
set(_out "// Generated from apps/tpsc/report/ by embed.cmake; do not edit.\n")
string(APPEND _out "namespace tpsc::cli::report_assets {\n")
foreach(_pair "kTemplate;template.html" "kStyle;report.css" "kScript;report.js")
  list(GET _pair 0 _name)
  list(GET _pair 1 _file)
  file(READ ${DIR}/${_file} _hex HEX)
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "'\\\\x\\1'," _bytes "${_hex}")
  string(APPEND _out "extern const char ${_name}[];\nconst char ${_name}[] = {${_bytes}'\\0'};\n")
endforeach()
string(APPEND _out "}  // namespace tpsc::cli::report_assets\n")
file(WRITE ${OUT}.tmp "${_out}")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)
