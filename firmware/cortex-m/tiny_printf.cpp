// flexjoint firmware test: vsnprintf/snprintf for the target, replacing
// newlib's (whose floating-point path reaches malloc through _dtoa_r). The
// library formats its diagnostics with them (status.hpp, validation.hpp);
// this covers what they use: %d %i %u %x %ld %lu %zu %s %c %% and %g %e %f
// with a precision (default 6), flags '-' '0' '+' and a width. No heap, no
// locale, no errno.
#include <cmath>
#include <cstdarg>
#include <cstddef>
#include <cstdint>

namespace {

struct Out {
  char* buf;
  std::size_t cap;
  std::size_t n = 0;
  void put(char c) noexcept {
    if (n + 1 < cap) buf[n] = c;
    ++n;
  }
  void puts(const char* s, std::size_t len) noexcept {
    for (std::size_t i = 0; i < len; ++i) put(s[i]);
  }
};

struct Spec {
  bool left = false, zero = false, plus = false;
  int width = 0;
  int precision = -1;
};

void pad_emit(Out& o, const Spec& sp, const char* body, std::size_t len, bool numeric) noexcept {
  const std::size_t w = sp.width > 0 ? static_cast<std::size_t>(sp.width) : 0;
  std::size_t pad = w > len ? w - len : 0;
  if (!sp.left && !(sp.zero && numeric)) {
    while (pad-- > 0) o.put(' ');
    pad = 0;
  }
  if (!sp.left && sp.zero && numeric) {
    std::size_t start = 0;
    if (len > 0 && (body[0] == '-' || body[0] == '+')) {
      o.put(body[0]);
      start = 1;
    }
    while (pad-- > 0) o.put('0');
    o.puts(body + start, len - start);
    return;
  }
  o.puts(body, len);
  while (pad-- > 0) o.put(' ');
}

std::size_t format_unsigned(std::uint64_t v, unsigned base, char* out) noexcept {
  char tmp[24];
  std::size_t n = 0;
  do {
    tmp[n++] = "0123456789abcdef"[v % base];
    v /= base;
  } while (v > 0);
  for (std::size_t i = 0; i < n; ++i) out[i] = tmp[n - 1 - i];
  return n;
}

/// Decimal digits of |v| rounded to `sig` significant digits: digits[0..sig)
/// and the decimal exponent of the first digit. v finite and non-zero.
int decimal_digits(double v, int sig, char* digits) noexcept {
  int e10 = static_cast<int>(std::floor(std::log10(v)));
  double m = v / std::pow(10.0, e10);  // [1, 10) up to rounding
  if (m >= 10.0) {
    m /= 10.0;
    ++e10;
  } else if (m < 1.0) {
    m *= 10.0;
    --e10;
  }
  // Round m to sig digits as an integer.
  double scaled = std::floor(m * std::pow(10.0, sig - 1) + 0.5);
  if (scaled >= std::pow(10.0, sig)) {
    scaled /= 10.0;
    ++e10;
  }
  for (int i = sig - 1; i >= 0; --i) {
    const double q = std::floor(scaled / 10.0);
    digits[i] = static_cast<char>('0' + static_cast<int>(scaled - 10.0 * q));
    scaled = q;
  }
  return e10;
}

std::size_t format_double(double v, char conv, int precision, bool plus, char* out) noexcept {
  std::size_t n = 0;
  if (std::isnan(v)) {
    const char* s = "nan";
    while (*s != '\0') out[n++] = *s++;
    return n;
  }
  if (std::signbit(v)) {
    out[n++] = '-';
    v = -v;
  } else if (plus) {
    out[n++] = '+';
  }
  if (std::isinf(v)) {
    const char* s = "inf";
    while (*s != '\0') out[n++] = *s++;
    return n;
  }
  if (precision < 0) precision = 6;
  if (precision > 17) precision = 17;
  char digits[40];
  bool strip = false;
  bool exp_style = conv == 'e';
  int sig = 0, e10 = 0;
  if (conv == 'g') {
    sig = precision == 0 ? 1 : precision;
    e10 = v == 0.0 ? 0 : decimal_digits(v, sig, digits);
    if (v == 0.0)
      for (int i = 0; i < sig; ++i) digits[i] = '0';
    exp_style = e10 < -4 || e10 >= sig;
    strip = true;
  } else if (conv == 'e') {
    sig = precision + 1;
    e10 = v == 0.0 ? 0 : decimal_digits(v, sig, digits);
    if (v == 0.0)
      for (int i = 0; i < sig; ++i) digits[i] = '0';
  } else {  // 'f': digits up to 10^-precision
    if (v != 0.0 && v >= 1e17) {
      exp_style = true;  // out of this formatter's range: fall back to e
      sig = precision + 1;
      e10 = decimal_digits(v, sig, digits);
    } else {
      const int lead = v >= 1.0 ? static_cast<int>(std::floor(std::log10(v))) + 1 : 1;
      sig = lead + precision;
      if (sig > 36) sig = 36;
      const double scaled = std::floor(v * std::pow(10.0, precision) + 0.5);
      double s = scaled;
      for (int i = sig - 1; i >= 0; --i) {
        const double q = std::floor(s / 10.0);
        digits[i] = static_cast<char>('0' + static_cast<int>(s - 10.0 * q));
        s = q;
      }
      e10 = lead - 1;
    }
  }
  if (exp_style) {
    int last = sig;
    if (strip)
      while (last > 1 && digits[last - 1] == '0') --last;
    out[n++] = digits[0];
    if (last > 1) {
      out[n++] = '.';
      for (int i = 1; i < last; ++i) out[n++] = digits[i];
    }
    out[n++] = 'e';
    out[n++] = e10 < 0 ? '-' : '+';
    const int ae = e10 < 0 ? -e10 : e10;
    if (ae < 10) out[n++] = '0';
    n += format_unsigned(static_cast<std::uint64_t>(ae), 10, out + n);
    return n;
  }
  // Fixed style: digits[0] has weight 10^e10.
  int int_digits = e10 >= 0 ? e10 + 1 : 0;
  int frac_len = sig - int_digits;  // digits after the point that we have
  if (e10 < 0) frac_len = sig;      // leading zeros come first
  if (int_digits == 0) {
    out[n++] = '0';
  } else {
    for (int i = 0; i < int_digits; ++i) out[n++] = i < sig ? digits[i] : '0';
  }
  char frac[48];
  int nf = 0;
  if (e10 < 0) {
    for (int i = 0; i < -e10 - 1; ++i) frac[nf++] = '0';
    for (int i = 0; i < sig; ++i) frac[nf++] = digits[i];
  } else {
    for (int i = int_digits; i < sig; ++i) frac[nf++] = digits[i];
  }
  (void)frac_len;
  if (strip)
    while (nf > 0 && frac[nf - 1] == '0') --nf;
  if (nf > 0) {
    out[n++] = '.';
    for (int i = 0; i < nf; ++i) out[n++] = frac[i];
  }
  return n;
}

}  // namespace

extern "C" int vsnprintf(char* buf, std::size_t cap, const char* fmt, va_list args) {
  Out o{buf, cap};
  for (const char* f = fmt; *f != '\0'; ++f) {
    if (*f != '%') {
      o.put(*f);
      continue;
    }
    ++f;
    Spec sp;
    for (;; ++f) {
      if (*f == '-') sp.left = true;
      else if (*f == '0') sp.zero = true;
      else if (*f == '+') sp.plus = true;
      else if (*f == ' ' || *f == '#') continue;
      else break;
    }
    if (*f == '*') {
      sp.width = va_arg(args, int);
      ++f;
    } else {
      while (*f >= '0' && *f <= '9') sp.width = sp.width * 10 + (*f++ - '0');
    }
    if (*f == '.') {
      ++f;
      sp.precision = 0;
      if (*f == '*') {
        sp.precision = va_arg(args, int);
        ++f;
      } else {
        while (*f >= '0' && *f <= '9') sp.precision = sp.precision * 10 + (*f++ - '0');
      }
    }
    int lng = 0;  // 1 l, 2 ll, 3 z
    while (*f == 'l' || *f == 'z' || *f == 'h') {
      if (*f == 'l') ++lng;
      if (*f == 'z') lng = 3;
      ++f;
    }
    char body[64];
    std::size_t len = 0;
    switch (*f) {
      case 'd':
      case 'i': {
        const long long v = lng == 2 ? va_arg(args, long long)
                            : lng == 1 ? va_arg(args, long)
                            : lng == 3 ? static_cast<long long>(va_arg(args, std::ptrdiff_t))
                                       : va_arg(args, int);
        std::uint64_t mag = v < 0 ? static_cast<std::uint64_t>(0) - static_cast<std::uint64_t>(v)
                                  : static_cast<std::uint64_t>(v);
        if (v < 0) body[len++] = '-';
        else if (sp.plus) body[len++] = '+';
        len += format_unsigned(mag, 10, body + len);
        pad_emit(o, sp, body, len, true);
        break;
      }
      case 'u':
      case 'x': {
        const std::uint64_t v = lng == 2 ? va_arg(args, unsigned long long)
                                : lng == 1 ? va_arg(args, unsigned long)
                                : lng == 3 ? va_arg(args, std::size_t)
                                           : va_arg(args, unsigned);
        len = format_unsigned(v, *f == 'x' ? 16u : 10u, body);
        pad_emit(o, sp, body, len, true);
        break;
      }
      case 'g':
      case 'e':
      case 'f': {
        len = format_double(va_arg(args, double), *f, sp.precision, sp.plus, body);
        pad_emit(o, sp, body, len, true);
        break;
      }
      case 's': {
        const char* s = va_arg(args, const char*);
        if (s == nullptr) s = "(null)";
        std::size_t sl = 0;
        while (s[sl] != '\0' && (sp.precision < 0 || sl < static_cast<std::size_t>(sp.precision))) ++sl;
        pad_emit(o, sp, s, sl, false);
        break;
      }
      case 'c': {
        body[0] = static_cast<char>(va_arg(args, int));
        pad_emit(o, sp, body, 1, false);
        break;
      }
      case '%': o.put('%'); break;
      case '\0': --f; break;
      default: o.put('%'); o.put(*f); break;
    }
  }
  if (cap > 0) buf[o.n < cap ? o.n : cap - 1] = '\0';
  return static_cast<int>(o.n);
}

extern "C" int snprintf(char* buf, std::size_t cap, const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  const int n = vsnprintf(buf, cap, fmt, args);
  va_end(args);
  return n;
}
