
/* floor(x): beyond 2^{{ bits }} every {{ real }} is integral, and a non-finite x is returned as it is */
static casadi_real {{ prefix }}_floor(casadi_real x) {
  casadi_real t;
  if (!({{ fabs }}(x) < {{ integral }})) return x;
  t = (casadi_real)({{ cast }})x;
  return t > x ? t - 1 : t;
}
