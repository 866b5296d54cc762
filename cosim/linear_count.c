/* The determinant that the growing-mode count (cosim/linearize.py, count_unstable) evaluates
 * along the circle |z| = radius: for each angle a, z = radius e^(i a), the lines' Schur
 * complement with each column k divided by z^S_k,
 *
 *     M(z) = I - P(z) diag(z^-S),   P[i][k] = sum over pairs j = (r, k) of
 *                                   z^r (push[j][i] + sum_p Tg[p][j m + i] / (z - pole_p)),
 *
 * and det M(z) by Gaussian elimination with partial pivoting (wc_count_det). Where every line
 * has the same length S, det M(z) = det(I - w P(z)) with w = z^-S is a polynomial of degree m
 * in w whose coefficients depend on z alone: wc_count_poly gives them (from det(I - w P) at
 * the m + 1 roots of unity w, by the discrete Fourier transform), so that one evaluation of
 * P serves every delay of a scan. The same arithmetic as the NumPy path of the count (which
 * runs without a compiler), one point at a time. Compiled by cosim/linear_count.py. */
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int n_poles, q, m;
    const double *poles_re, *poles_im;
    const int *pair_r, *pair_k;
    const double *tg_re, *tg_im;   /* n_poles x (q m) */
    const double *push;            /* q x m */
    double complex *inv, *Y, *P, *M;
    double *yr, *yi;
} Work;

static int work_alloc(Work *w)
{
    int qm = w->q * w->m > 0 ? w->q * w->m : 1, mm = w->m > 0 ? w->m * w->m : 1;
    w->inv = malloc(sizeof(double complex) * (w->n_poles > 0 ? w->n_poles : 1));
    w->Y = malloc(sizeof(double complex) * qm);
    w->P = malloc(sizeof(double complex) * mm);
    w->M = malloc(sizeof(double complex) * mm);
    w->yr = malloc(sizeof(double) * qm);
    w->yi = malloc(sizeof(double) * qm);
    return w->inv && w->Y && w->P && w->M && w->yr && w->yi ? 0 : -1;
}

static void work_free(Work *w)
{
    free(w->inv); free(w->Y); free(w->P); free(w->M); free(w->yr); free(w->yi);
}

/* P(z) into w->P (row i, column k) */
static void schur_P(Work *w, double complex z)
{
    int q = w->q, m = w->m;
    for (int p = 0; p < w->n_poles; p++) {
        double dr = creal(z) - w->poles_re[p], di = cimag(z) - w->poles_im[p];
        double d2 = dr * dr + di * di;
        w->inv[p] = dr / d2 - I * (di / d2);
    }
    /* Y = sum_p inv_p Tg[p], in real arithmetic */
    for (int j = 0; j < q * m; j++) {
        w->yr[j] = 0.0;
        w->yi[j] = 0.0;
    }
    for (int p = 0; p < w->n_poles; p++) {
        const double *rr = w->tg_re + (size_t)p * q * m, *ri = w->tg_im + (size_t)p * q * m;
        double wr = creal(w->inv[p]), wi = cimag(w->inv[p]);
        for (int j = 0; j < q * m; j++) {
            w->yr[j] += wr * rr[j] - wi * ri[j];
            w->yi[j] += wr * ri[j] + wi * rr[j];
        }
    }
    for (int j = 0; j < q * m; j++)
        w->Y[j] = w->yr[j] + I * w->yi[j];
    for (int i = 0; i < m * m; i++)
        w->P[i] = 0.0;
    for (int j = 0; j < q; j++) {
        int k = w->pair_k[j];
        double complex zr = 1.0;
        for (int e = 0; e < w->pair_r[j]; e++)
            zr *= z;
        for (int i = 0; i < m; i++)
            w->P[i * m + k] += zr * (w->Y[j * m + i] + w->push[j * m + i]);
    }
}

/* det of the m x m matrix M (destroyed), by elimination with partial pivoting */
static double complex det(double complex *M, int m)
{
    double complex d = 1.0;
    for (int c = 0; c < m; c++) {
        int piv = c;
        double best = fabs(creal(M[c * m + c])) + fabs(cimag(M[c * m + c]));
        for (int i = c + 1; i < m; i++) {
            double v = fabs(creal(M[i * m + c])) + fabs(cimag(M[i * m + c]));
            if (v > best) { best = v; piv = i; }
        }
        if (best == 0.0)
            return 0.0;
        if (piv != c) {
            for (int k = 0; k < m; k++) {
                double complex tmp = M[c * m + k];
                M[c * m + k] = M[piv * m + k];
                M[piv * m + k] = tmp;
            }
            d = -d;
        }
        double complex pv = M[c * m + c], pinv = 1.0 / pv;
        d *= pv;
        for (int i = c + 1; i < m; i++) {
            double complex f = M[i * m + c] * pinv;
            if (f != 0.0)
                for (int k = c + 1; k < m; k++)
                    M[i * m + k] -= f * M[c * m + k];
        }
    }
    return d;
}

#define WORK(w) Work w = {n_poles, q, m, poles_re, poles_im, pair_r, pair_k, tg_re, tg_im, push, \
                          NULL, NULL, NULL, NULL, NULL, NULL}

int wc_count_det(int n_angles, const double *angles, double radius,
                 int n_poles, const double *poles_re, const double *poles_im,
                 int q, int m, const int *pair_r, const int *pair_k,
                 const double *tg_re, const double *tg_im, const double *push,
                 const int *size, double *out_re, double *out_im)
{
    WORK(w);
    double *shrink = malloc(sizeof(double) * (m > 0 ? m : 1));
    if (work_alloc(&w) != 0 || !shrink) {
        work_free(&w);
        free(shrink);
        return -1;
    }
    for (int k = 0; k < m; k++)
        shrink[k] = pow(radius, -size[k]);
    for (int t = 0; t < n_angles; t++) {
        double a = angles[t];
        double complex z = radius * (cos(a) + I * sin(a));
        schur_P(&w, z);
        for (int k = 0; k < m; k++) {
            double ang = -a * size[k];
            double complex s = shrink[k] * (cos(ang) + I * sin(ang));
            for (int i = 0; i < m; i++)
                w.M[i * m + k] = (i == k ? 1.0 : 0.0) - w.P[i * m + k] * s;
        }
        double complex d = det(w.M, m);
        out_re[t] = creal(d);
        out_im[t] = cimag(d);
    }
    work_free(&w);
    free(shrink);
    return 0;
}

/* the coefficients c_0..c_m (out: n_angles x (m + 1)) of det(I - w P(z)) = sum_j c_j w^j */
int wc_count_poly(int n_angles, const double *angles, double radius,
                  int n_poles, const double *poles_re, const double *poles_im,
                  int q, int m, const int *pair_r, const int *pair_k,
                  const double *tg_re, const double *tg_im, const double *push,
                  double *out_re, double *out_im)
{
    WORK(w);
    double complex *f = malloc(sizeof(double complex) * (m + 1));
    double complex *roots = malloc(sizeof(double complex) * (m + 1));
    if (work_alloc(&w) != 0 || !f || !roots) {
        work_free(&w);
        free(f);
        free(roots);
        return -1;
    }
    for (int l = 0; l <= m; l++) {
        double ang = 2.0 * M_PI * l / (m + 1);
        roots[l] = cos(ang) + I * sin(ang);
    }
    for (int t = 0; t < n_angles; t++) {
        double a = angles[t];
        double complex z = radius * (cos(a) + I * sin(a));
        schur_P(&w, z);
        for (int l = 0; l <= m; l++) {
            for (int i = 0; i < m; i++)
                for (int k = 0; k < m; k++)
                    w.M[i * m + k] = (i == k ? 1.0 : 0.0) - w.P[i * m + k] * roots[l];
            f[l] = det(w.M, m);
        }
        for (int j = 0; j <= m; j++) {   /* c_j = (1/(m+1)) sum_l f_l w_l^-j */
            double complex c = 0.0;
            for (int l = 0; l <= m; l++)
                c += f[l] * conj(roots[(j * l) % (m + 1)]);
            c /= (m + 1);
            out_re[(size_t)t * (m + 1) + j] = creal(c);
            out_im[(size_t)t * (m + 1) + j] = cimag(c);
        }
    }
    work_free(&w);
    free(f);
    free(roots);
    return 0;
}

/* One delay's first pass of the count from the coefficients of wc_count_poly (coeffs:
 * n_angles x (m + 1)): f = det(I - w P) at w = radius^-S e^(-i S a) (Horner) at every angle,
 * into f_re/f_im; for every interval of consecutive angles whose phase turns by at most pi/4
 * (or shorter than 1e-13), its turn is added to the returned winding and todo[t] = 0, else
 * todo[t] = 1 (to be refined by the caller, as count_unstable does). */
double wc_count_first(int n_angles, const double *angles, int m, const double *c_re,
                      const double *c_im, int S, double radius, double *f_re, double *f_im,
                      signed char *todo)
{
    double shrink = pow(radius, -S);
    for (int t = 0; t < n_angles; t++) {
        double ang = -S * angles[t];
        double complex w = shrink * (cos(ang) + I * sin(ang));
        const double *cr = c_re + (size_t)t * (m + 1), *ci = c_im + (size_t)t * (m + 1);
        double complex f = cr[m] + I * ci[m];
        for (int j = m - 1; j >= 0; j--)
            f = f * w + (cr[j] + I * ci[j]);
        f_re[t] = creal(f);
        f_im[t] = cimag(f);
    }
    double winding = 0.0;
    for (int t = 0; t + 1 < n_angles; t++) {
        /* the turn from f[t] to f[t+1]: arg(f[t+1] conj(f[t])) */
        double re = f_re[t + 1] * f_re[t] + f_im[t + 1] * f_im[t];
        double im = f_im[t + 1] * f_re[t] - f_re[t + 1] * f_im[t];
        if ((re > 0.0 && fabs(im) <= re) || angles[t + 1] - angles[t] < 1e-13) {
            winding += atan2(im, re);
            todo[t] = 0;
        } else {
            double step = atan2(im, re);    /* within pi/4 exactly at the boundary */
            if (fabs(step) <= M_PI / 4) {
                winding += step;
                todo[t] = 0;
            } else {
                todo[t] = 1;
            }
        }
    }
    return winding;
}
