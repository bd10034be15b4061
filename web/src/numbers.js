// Number helpers shared by the view (grid spacing) and the panel (slider steps).

/** The 1, 2 or 5 × 10^k nearest to `value` (on a log scale). */
export function niceStep(value) {
  if (!(value > 0) || !Number.isFinite(value)) return 1;
  const power = Math.floor(Math.log10(value));
  const base = 10 ** power;
  const mantissa = value / base;
  const choices = [1, 2, 5, 10];
  let best = 1;
  for (const choice of choices) {
    if (Math.abs(Math.log(mantissa / choice)) < Math.abs(Math.log(mantissa / best))) best = choice;
  }
  return parseFloat((best * base).toPrecision(12));
}
