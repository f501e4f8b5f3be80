/* An SX Function's instructions run for n points at once (predyn.optim.tape).

   Register r of point c lives at w[r * n + c], so each instruction is one loop over the
   points: the dispatch is paid once per instruction, not once per instruction and point.
   Point c's nonzeros of input i start at x[i] + c * nnz_in[i] (of output i: y[i] + c * nnz_out[i]),
   the layout of a CasADi Function mapped over the points; every input must be given. Two
   registers are the same block or disjoint, so an instruction may write where it reads
   (no restrict). The operations are CasADi's own,
   in its order, in IEEE double precision: the results are the virtual machine's. */
#include <math.h>
#include <stdint.h>

enum {
  T_ADD = 1, T_SUB, T_MUL, T_DIV, T_NEG, T_SQ, T_TWICE, T_SIN, T_COS, T_TAN, T_SQRT, T_EXP, T_LOG,
  T_ASIN, T_ACOS, T_ATAN, T_ATAN2, T_TANH, T_FABS, T_POW, T_FMIN, T_FMAX, T_INV, T_ASSIGN,
  T_CONST, T_INPUT, T_OUTPUT, T_SIGN, T_LT, T_LE, T_EQ, T_NE, T_IF_ELSE_ZERO,
  T_NOT, T_AND, T_OR
};

/* 0 on success, else 1 + the index of the first instruction with an unknown code. */
int tape_eval(int64_t n_instructions, const uint8_t *code, const int32_t *out, const int32_t *a,
              const int32_t *b, const double *constants, int64_t n, const double *const *x,
              const int64_t *nnz_in, double *const *y, const int64_t *nnz_out, double *w) {
  for (int64_t i = 0; i < n_instructions; i++) {
    double *o = w + (int64_t)out[i] * n;
    const double *p = w + (int64_t)a[i] * n;
    const double *q = w + (int64_t)b[i] * n;
    int64_t c;
    switch (code[i]) {
    case T_ADD: for (c = 0; c < n; c++) o[c] = p[c] + q[c]; break;
    case T_SUB: for (c = 0; c < n; c++) o[c] = p[c] - q[c]; break;
    case T_MUL: for (c = 0; c < n; c++) o[c] = p[c] * q[c]; break;
    case T_DIV: for (c = 0; c < n; c++) o[c] = p[c] / q[c]; break;
    case T_NEG: for (c = 0; c < n; c++) o[c] = -p[c]; break;
    case T_SQ: for (c = 0; c < n; c++) o[c] = p[c] * p[c]; break;
    case T_TWICE: for (c = 0; c < n; c++) o[c] = p[c] + p[c]; break;
    case T_SIN: for (c = 0; c < n; c++) o[c] = sin(p[c]); break;
    case T_COS: for (c = 0; c < n; c++) o[c] = cos(p[c]); break;
    case T_TAN: for (c = 0; c < n; c++) o[c] = tan(p[c]); break;
    case T_SQRT: for (c = 0; c < n; c++) o[c] = sqrt(p[c]); break;
    case T_EXP: for (c = 0; c < n; c++) o[c] = exp(p[c]); break;
    case T_LOG: for (c = 0; c < n; c++) o[c] = log(p[c]); break;
    case T_ASIN: for (c = 0; c < n; c++) o[c] = asin(p[c]); break;
    case T_ACOS: for (c = 0; c < n; c++) o[c] = acos(p[c]); break;
    case T_ATAN: for (c = 0; c < n; c++) o[c] = atan(p[c]); break;
    case T_ATAN2: for (c = 0; c < n; c++) o[c] = atan2(p[c], q[c]); break;
    case T_TANH: for (c = 0; c < n; c++) o[c] = tanh(p[c]); break;
    case T_FABS: for (c = 0; c < n; c++) o[c] = fabs(p[c]); break;
    case T_POW: for (c = 0; c < n; c++) o[c] = pow(p[c], q[c]); break;
    case T_FMIN: for (c = 0; c < n; c++) o[c] = fmin(p[c], q[c]); break;
    case T_FMAX: for (c = 0; c < n; c++) o[c] = fmax(p[c], q[c]); break;
    case T_INV: for (c = 0; c < n; c++) o[c] = 1. / p[c]; break;
    case T_ASSIGN: for (c = 0; c < n; c++) o[c] = p[c]; break;
    case T_SIGN: for (c = 0; c < n; c++) o[c] = p[c] < 0 ? -1. : p[c] > 0 ? 1. : p[c]; break;
    case T_LT: for (c = 0; c < n; c++) o[c] = p[c] < q[c]; break;
    case T_LE: for (c = 0; c < n; c++) o[c] = p[c] <= q[c]; break;
    case T_EQ: for (c = 0; c < n; c++) o[c] = p[c] == q[c]; break;
    case T_NE: for (c = 0; c < n; c++) o[c] = p[c] != q[c]; break;
    case T_NOT: for (c = 0; c < n; c++) o[c] = !p[c]; break;
    case T_AND: for (c = 0; c < n; c++) o[c] = p[c] && q[c]; break;
    case T_OR: for (c = 0; c < n; c++) o[c] = p[c] || q[c]; break;
    case T_IF_ELSE_ZERO: for (c = 0; c < n; c++) o[c] = p[c] == 0 ? 0. : q[c]; break;
    case T_CONST: {
      const double v = constants[a[i]];
      for (c = 0; c < n; c++) o[c] = v;
    } break;
    case T_INPUT: { /* a: the input, b: its nonzero */
      const double *xi = x[a[i]] + b[i];
      const int64_t stride = nnz_in[a[i]];
      for (c = 0; c < n; c++) o[c] = xi[c * stride];
    } break;
    case T_OUTPUT: { /* out: the output, b: its nonzero; a: the register */
      double *yi = y[out[i]] + b[i];
      const int64_t stride = nnz_out[out[i]];
      const double *r = w + (int64_t)a[i] * n;
      for (c = 0; c < n; c++) yi[c * stride] = r[c];
    } break;
    default: return (int)(1 + i);
    }
  }
  return 0;
}
