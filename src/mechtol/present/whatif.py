"""The what-if section of the report page: the tolerances as live inputs, the first-order answers
recomputed in the browser as they change.

mechtol's first-order model is a handful of matrices: the sensitivities S at the analysed position
and, for a point, its path-normal rows u_k^T S_k along the sweep; the tolerances with each one's
tol/sigma ratio, the parameters' correlation, the joint clearances' and zones' fixed parts, the spec
limits and the cost models. They are embedded in the page as JSON (``mechtol-whatif-model``) and a
short plain script (no library, no network, no build step) evaluates, for the tolerances t:

- sigma_j = t_j / k_j (k_j the declared tol/sigma ratio: what ``--tol`` keeps);
- worst case (4.17) sum_j |S_ij| t_j, RSS (4.18) sqrt(S diag(sigma) R diag(sigma) S^T), the percent
  contributions S_ij^2 sigma_j^2 / Var_i, the 3-sigma ellipse of the point (4.21)-(4.23);
- the first-order rejects against spec limits, Phi((lsl - mu)/sigma) + Phi((mu - usl)/sigma), with
  Phi from a complementary error function (series below 2, a continued fraction above: relative
  error ~1e-15 in the tails, where 1 - Phi would lose it);
- the n-sigma band and its worst case over the sweep, and the cost of the tolerances.

The result is written unrounded to ``mechtol-whatif-result`` (what the browser tests read back);
the URL fragment ``#tol=r2:0.02,r1:0.01`` sets tolerances on load. With JavaScript off the section
reads as a table of the declared tolerances and their answers. These are first-order answers: the
section names the command line that runs the nonlinear methods with the changed tolerances. It is
the page's, not the notebook display's: notebook frontends do not run a result's script unless the
notebook is trusted, so a result there shows its tables only.

Examples
--------
>>> "function erfc" in SCRIPT and "mechtol-whatif-result" in SCRIPT
True
"""

from __future__ import annotations

import html
import json
import math

import numpy as np

from ..analysis.dlm import sensitivity_along

__all__ = ["whatif_model", "whatif_section", "SCRIPT"]

#: the slider spans the declared tolerance times 10^(-RANGE) .. 10^RANGE
RANGE = 1.0


def _blocks_fixed(sens, rows):
    """The joint clearances' and zones' variance, worst case and own variance terms (its columns'
    S_ic^2 Var_c, what :attr:`Sensitivity.source_contribution` counts) for each row of S, held fixed."""
    var = np.zeros(len(rows))
    worst = np.zeros(len(rows))
    comps = []
    for b in sens.blocks:
        cols = list(b.columns)
        C = sens.parameter_covariance[np.ix_(cols, cols)]
        var += np.einsum("ri,ij,rj->r", rows[:, cols], C, rows[:, cols])
        worst += b.radius * np.hypot(rows[:, cols[0]], rows[:, cols[1]])
        comps.append((b.name, rows[:, cols] ** 2 @ np.diag(C)))
    return var, worst, comps


def whatif_model(result, band=None, *, source: str | None = None) -> dict:
    """The first-order model the page's script evaluates (module docstring), plain data."""
    model, sens, sol = result.model, result.sensitivity, result.solution
    mask = sens._own
    names = [n for n, m in zip(sens.parameter_names, mask) if m]
    idx = [sens.parameter_names.index(n) for n in names]
    C = sens.parameter_covariance
    sd = np.sqrt(np.diag(C))
    with np.errstate(invalid="ignore", divide="ignore"):
        R = np.where(np.outer(sd, sd) > 0, C / np.outer(sd, sd), 0.0)
    np.fill_diagonal(R, 1.0)
    S = sens.S
    fixed_var, fixed_worst, block_parts = _blocks_fixed(sens, S)
    cols_b = [c for b in sens.blocks for c in b.columns]
    Cb = np.zeros_like(C)
    Cb[np.ix_(cols_b, cols_b)] = C[np.ix_(cols_b, cols_b)]
    params = []
    for n, k in zip(names, idx):
        p = model.parameters[n]
        params.append({"name": n, "tol": float(sens.tol[k]), "sigma": float(sens.sigma[k]),
                       "ratio": float(sens.tol[k] / sens.sigma[k]), "nominal": p.nominal, "unit": p.unit or "",
                       "distribution": p.distribution, "shift": p.shift, "measured": p.fit is not None})
    outputs = []
    for i, o in enumerate(sens.output_names):
        out = model.outputs.get(o)
        outputs.append({"name": o, "nominal": float(sol.y[i] / model.compiled.y_scale[i]),
                        "lsl": None if out is None else out.lsl, "usl": None if out is None else out.usl})
    point = None
    if result.ellipse is not None:
        point = [sens.output_names.index(n) for n in result.ellipse.names]
    data = {"problem": source, "name": model.name, "at": dict(sol.at), "parameters": params, "outputs": outputs,
            "S": S[:, idx].tolist(), "R": R[np.ix_(idx, idx)].tolist(),
            "fixed": {"cov": (S @ Cb @ S.T).tolist(), "worst": fixed_worst.tolist(),
                      "blocks": [{"name": name, "var": v.tolist()} for name, v in block_parts]},
            "point": point, "band": None, "costs": {}, "warnings": _warnings(result)}
    for n, p in zip(names, params):
        cost = model.costs.get(n)
        if cost is not None:       # the cost is of the allocated quantity, ratio x sigma (its process's ratio)
            data["costs"][n] = {"model": cost.model, "a": cost.a, "b": cost.b, "k": cost.k, "m": cost.m,
                                "ratio": cost.ratio or p["ratio"]}
    if band is not None and len(band.outputs) == 2:
        sens_along = sensitivity_along(band.sweep)
        comps = [sens_along[0].output_names.index(o) for o in band.outputs]
        rows = np.array([u @ s.S[comps] for u, s in zip(band.normal, sens_along)])
        ok = np.all(np.isfinite(rows), axis=1)
        fixed = [_blocks_fixed(s, np.where(o, r, 0.0)[None]) for s, r, o in zip(sens_along, rows, ok)]
        bvar, bworst = np.array([f[0][0] for f in fixed]), np.array([f[1][0] for f in fixed])
        data["band"] = {"input": band.input, "values": band.values.tolist(), "n": band.n,
                        "rows": [r[idx].tolist() if o else None for r, o in zip(rows, ok)],
                        "fixed_var": bvar.tolist(), "fixed_worst": bworst.tolist(),
                        "unit": model.length_unit or ""}
    return data


def _warnings(result) -> list[str]:
    """The page's own warnings that the linear model is not to be trusted, carried to the live numbers."""
    out = []
    for name, r in (result.rejects or {}).items():
        for d in r.disagreements:
            if d["method"] == "first_order":
                out.append(f"{name}: {d['note']}")
    si = result.sobol
    if si is not None and si.flagged:
        out.append(f"the DLM contributions of {', '.join(si.flagged)} disagree with the Sobol indices by more "
                   "than 10 points: the linear model is not to be trusted there")
    if result.sensitivity.condition > 1e8:
        out.append(f"dh/dU is ill-conditioned here (condition {result.sensitivity.condition:.3g}): near a toggle "
                   "the first-order model misses what moves the outputs")
    return out


def _cell(value, digits: int = 5) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def whatif_section(result, band=None, *, source: str | None = None) -> str:
    """The section's HTML: the embedded model, the inputs, the live tables and figures, the script."""
    data = whatif_model(result, band, source=source)
    sens = result.sensitivity
    rows = []
    for p in data["parameters"]:
        n = html.escape(p["name"])
        lo, hi = p["tol"] * 10 ** -RANGE, p["tol"] * 10 ** RANGE
        rows.append(f'<tr><td>{n}</td><td><input type="number" class="wi-tol" data-name="{n}" value="{p["tol"]!r}" '
                    f'step="any" min="0" style="width:8em"></td><td><input type="range" class="wi-slider" '
                    f'data-name="{n}" min="{math.log10(lo)!r}" max="{math.log10(hi)!r}" step="0.001" '
                    f'value="{math.log10(p["tol"])!r}"></td><td>{_cell(p["tol"])}</td>'
                    f'<td class="wi-sigma" data-name="{n}">{_cell(p["sigma"])}</td>'
                    f'<td>{html.escape(p["unit"])}</td></tr>')
    inputs = ('<table class="mechtol"><caption>Tolerances (±, declared units)</caption><thead><tr><th>parameter</th>'
              '<th>tolerance</th><th>0.1× … 10×</th><th>declared</th><th>sigma</th><th>unit</th></tr></thead><tbody>'
              + "".join(rows) + "</tbody></table>")
    limits = [o for o in data["outputs"] if o["lsl"] is not None or o["usl"] is not None]
    head = "<th>output</th><th>worst case ±</th><th>RSS sigma</th><th>3 sigma</th>" + (
        "<th>rejects, first order (ppm)</th>" if limits else "")
    body = []
    for i, o in enumerate(data["outputs"]):
        n = html.escape(o["name"])
        rej = ""
        if limits:
            r = (result.rejects or {}).get(o["name"])
            rej = f'<td class="wi-rejects" data-name="{n}">{_cell(None if r is None else r.first_order)}</td>'
        body.append(f'<tr><td>{n}</td><td class="wi-worst" data-name="{n}">{_cell(sens.worst_case[i])}</td>'
                    f'<td class="wi-rss" data-name="{n}">{_cell(sens.rss[i])}</td>'
                    f'<td class="wi-rss3" data-name="{n}">{_cell(3 * sens.rss[i])}</td>{rej}</tr>')
    stack = (f'<table class="mechtol"><caption>Stack-ups at these tolerances</caption><thead><tr>{head}</tr></thead>'
             f'<tbody>{"".join(body)}</tbody></table>')
    warn = "".join(f'<p class="note wi-warning">Warning: {html.escape(w)}</p>' for w in data["warnings"])
    extras = ['<div id="wi-contrib"></div>']
    if data["point"] is not None:
        extras.append('<div id="wi-ellipse"></div>')
    if data["band"] is not None:
        extras.append('<div id="wi-band"></div>')
    if data["costs"]:
        extras.append('<p id="wi-cost"></p>')
    payload = json.dumps(data, allow_nan=False).replace("</", "<\\/")
    at = " ".join(f"--at {k}={v:g}" for k, v in data["at"].items())
    command = f"mechtol analyze {source or 'PROBLEM'} {at} --method all".replace("  ", " ")
    return "\n".join([
        "<h2>What if: the tolerances, live</h2>",
        '<p class="note">Change a tolerance and what follows is recomputed here, in the page: these are '
        "first-order answers (the DLM at the analysed position and along the sweep, each tolerance keeping its "
        "declared tol/sigma ratio). The nonlinear methods need mechtol: the command below runs them with the "
        "changed tolerances. With JavaScript off this section shows the declared tolerances.</p>",
        warn, inputs, '<p><button type="button" id="wi-reset">reset to the declared tolerances</button></p>',
        stack, *extras,
        f'<p>Run the nonlinear methods with these tolerances: <code id="wi-command">{html.escape(command)}</code></p>',
        '<p>The changed tolerances, to paste into [parameters]:</p><pre id="wi-toml">(none changed)</pre>',
        f'<script type="application/json" id="mechtol-whatif-model">{payload}</script>',
        '<script type="application/json" id="mechtol-whatif-result">{}</script>',
        f"<script>{SCRIPT}</script>"])


#: the page's script (plain JavaScript, no library): see the module docstring
SCRIPT = r"""
(function () {
  "use strict";
  var M = JSON.parse(document.getElementById("mechtol-whatif-model").textContent);
  var P = M.parameters, O = M.outputs, np_ = P.length, no = O.length;
  var declared = P.map(function (p) { return p.tol; });
  var t = declared.slice();

  // erfc: the series of erf below 2 (no cancellation: erf x = 2/sqrt(pi) e^-x^2 sum 2^n x^(2n+1)/(2n+1)!!),
  // a continued fraction (modified Lentz) above, so that the tails keep their relative accuracy
  function erfc(x) {
    if (x < 0) { return 2 - erfc(-x); }
    if (x < 2) {
      var term = x, sum = x, n = 0;
      while (Math.abs(term) > 1e-17 * Math.abs(sum)) { n += 1; term *= 2 * x * x / (2 * n + 1); sum += term; }
      return 1 - 2 / Math.sqrt(Math.PI) * Math.exp(-x * x) * sum;
    }
    var f = x, C = x, D = 0, k, a, delta;
    for (k = 1; k < 500; k++) {
      a = k / 2; D = x + a * D; D = 1 / D; C = x + a / C; delta = C * D; f *= delta;
      if (Math.abs(delta - 1) < 1e-16) { break; }
    }
    return Math.exp(-x * x) / Math.sqrt(Math.PI) / f;
  }
  function ndtr(z) { return 0.5 * erfc(-z / Math.SQRT2); }

  function quad(row, s) {          // row diag(s) R diag(s) row^T
    var v = 0, j, l;
    for (j = 0; j < np_; j++) { for (l = 0; l < np_; l++) { v += row[j] * s[j] * M.R[j][l] * s[l] * row[l]; } }
    return v;
  }
  function cost(name, sigma) {
    var c = M.costs[name], x = c.ratio * sigma;
    if (c.model === "reciprocal") { return c.a + c.b / x; }
    if (c.model === "power") { return c.a + c.b / Math.pow(x, c.k); }
    return c.a + c.b * Math.exp(-c.m * x);
  }

  function compute(t) {
    var s = P.map(function (p, j) { return t[j] / p.ratio; }), res = {tolerances: {}, sigma: {}, worst_case: {}, rss: {}, contribution: {}, rejects: {},
                             ellipse: null, band: null, cost: null};
    var i, j, k;
    P.forEach(function (p, j) { res.tolerances[p.name] = t[j]; res.sigma[p.name] = s[j]; });
    var V = [];
    for (i = 0; i < no; i++) {
      V.push([]);
      for (k = 0; k < no; k++) {
        var v = M.fixed.cov[i][k], jj, l;
        for (jj = 0; jj < np_; jj++) { for (l = 0; l < np_; l++) { v += M.S[i][jj] * s[jj] * M.R[jj][l] * s[l] * M.S[k][l]; } }
        V[i].push(v);
      }
    }
    O.forEach(function (o, i) {
      var w = M.fixed.worst[i];
      for (j = 0; j < np_; j++) { w += Math.abs(M.S[i][j]) * t[j]; }
      res.worst_case[o.name] = w;
      var rss = Math.sqrt(Math.max(V[i][i], 0));
      res.rss[o.name] = rss;
      var share = {};
      P.forEach(function (p, j) { share[p.name] = V[i][i] > 0 ? Math.pow(M.S[i][j] * s[j], 2) / V[i][i] : null; });
      M.fixed.blocks.forEach(function (b) { share[b.name] = V[i][i] > 0 ? b["var"][i] / V[i][i] : null; });
      res.contribution[o.name] = share;
      if (o.lsl !== null || o.usl !== null) {
        var p = 0;
        if (o.lsl !== null) { p += rss > 0 ? ndtr((o.lsl - o.nominal) / rss) : (o.nominal < o.lsl ? 1 : 0); }
        if (o.usl !== null) { p += rss > 0 ? ndtr(-(o.usl - o.nominal) / rss) : (o.nominal > o.usl ? 1 : 0); }
        res.rejects[o.name] = 1e6 * p;
      }
    });
    if (M.point !== null) {
      var a = M.point[0], b = M.point[1], vx = V[a][a], vy = V[b][b], vxy = V[a][b];
      var h = Math.hypot(vxy, (vy - vx) / 2);
      res.ellipse = {sigma1: Math.sqrt((vx + vy) / 2 + h), sigma2: Math.sqrt(Math.max(0, (vx + vy) / 2 - h)),
                     theta_R_deg: 0.5 * Math.atan2(2 * vxy, vy - vx) * 180 / Math.PI};
    }
    if (M.band !== null) {
      var B = M.band;
      res.band = {values: B.values, max_normal_error: [], worst_case_normal_error: []};
      B.rows.forEach(function (row, k) {
        if (row === null) { res.band.max_normal_error.push(null); res.band.worst_case_normal_error.push(null); return; }
        res.band.max_normal_error.push(B.n * Math.sqrt(Math.max(quad(row, s) + B.fixed_var[k], 0)));
        var w = B.fixed_worst[k];
        for (j = 0; j < np_; j++) { w += Math.abs(row[j]) * t[j]; }
        res.band.worst_case_normal_error.push(w);
      });
    }
    var names = Object.keys(M.costs);
    if (names.length) {
      res.cost = 0;
      P.forEach(function (p, j) { if (M.costs[p.name]) { res.cost += cost(p.name, s[j]); } });
    }
    return res;
  }

  function fmt(x) { return (x === null || !isFinite(x)) ? "" : Number(x.toPrecision(5)).toString(); }
  function each(cls, f) { Array.prototype.forEach.call(document.getElementsByClassName(cls), f); }
  function svg(w, h, inner) {
    return '<svg xmlns="http://www.w3.org/2000/svg" width="' + w + '" height="' + h + '" viewBox="0 0 ' + w + " " + h +
      '" style="font:11px sans-serif">' + inner + "</svg>";
  }

  var first = compute(declared);      // the declared tolerances' answers, drawn dashed beside the live ones
  function render() {
    var res = compute(t);
    each("wi-worst", function (e) { e.textContent = fmt(res.worst_case[e.dataset.name]); });
    each("wi-rss", function (e) { e.textContent = fmt(res.rss[e.dataset.name]); });
    each("wi-rss3", function (e) { e.textContent = fmt(3 * res.rss[e.dataset.name]); });
    each("wi-rejects", function (e) { e.textContent = fmt(res.rejects[e.dataset.name]); });
    each("wi-sigma", function (e) { e.textContent = fmt(res.sigma[e.dataset.name]); });
    // the contributions: one bar chart per output (the Pareto chart, largest first)
    var html = "";
    O.forEach(function (o) {
      var share = res.contribution[o.name], keys = Object.keys(share).filter(function (k) { return share[k] !== null; });
      keys.sort(function (x, y) { return share[y] - share[x]; });
      var rows = keys.map(function (k, n) {
        var w = Math.max(0, Math.min(1, share[k])) * 300;
        return '<text x="0" y="' + (14 * n + 11) + '">' + k + '</text><rect x="90" y="' + (14 * n + 2) +
          '" width="' + w.toFixed(1) + '" height="10" fill="#4a7ab5"></rect><text x="' + (95 + w).toFixed(1) + '" y="' +
          (14 * n + 11) + '">' + (100 * share[k]).toFixed(2) + " %</text>";
      }).join("");
      html += "<p><b>" + o.name + "</b>: percent of the variance</p>" + svg(460, 14 * keys.length + 4, rows);
    });
    document.getElementById("wi-contrib").innerHTML = html;
    if (res.ellipse !== null) {
      var E = res.ellipse, E0 = first.ellipse, R = 3 * Math.max(E.sigma1, E0.sigma1), sc = 90 / R;
      var ell = function (e, style) {
        return '<ellipse cx="110" cy="110" rx="' + (3 * e.sigma2 * sc).toFixed(2) + '" ry="' + (3 * e.sigma1 * sc).toFixed(2) +
          '" transform="rotate(' + e.theta_R_deg.toFixed(3) + ' 110 110)" ' + style + "></ellipse>";
      };
      document.getElementById("wi-ellipse").innerHTML = "<p><b>3-sigma ellipse of " + O[M.point[0]].name.split(".")[0] +
        "</b>: sigma1 " + fmt(E.sigma1) + ", sigma2 " + fmt(E.sigma2) + ", theta_R " + fmt(E.theta_R_deg) +
        " deg (dashed: the declared tolerances)</p>" + svg(220, 220, ell(E0, 'fill="none" stroke="#999" stroke-dasharray="4 3"') +
        ell(E, 'fill="rgba(74,122,181,0.2)" stroke="#4a7ab5"') + '<line x1="110" y1="10" x2="110" y2="210" stroke="#ddd"></line>' +
        '<line x1="10" y1="110" x2="210" y2="110" stroke="#ddd"></line>');
    }
    if (res.band !== null) {
      var xs = M.band.values, ys = res.band.max_normal_error, ys0 = first.band.max_normal_error;
      var top = Math.max.apply(null, ys.concat(ys0).filter(function (v) { return v !== null; })) * 1.1;
      var lo = xs[0], hi = xs[xs.length - 1];
      var line = function (vals, style) {
        var pts = [];
        vals.forEach(function (v, k) {
          if (v !== null) { pts.push((40 + 400 * (xs[k] - lo) / (hi - lo)).toFixed(1) + "," + (170 - 150 * v / top).toFixed(1)); }
        });
        return '<polyline fill="none" points="' + pts.join(" ") + '" ' + style + "></polyline>";
      };
      var mx = Math.max.apply(null, ys.filter(function (v) { return v !== null; }));
      document.getElementById("wi-band").innerHTML = "<p><b>" + M.band.n + "-sigma normal error over " + M.band.input +
        "</b>: largest " + fmt(mx) + " " + M.band.unit + " (dashed: the declared tolerances)</p>" +
        svg(460, 190, line(ys0, 'stroke="#999" stroke-dasharray="4 3"') + line(ys, 'stroke="#4a7ab5" stroke-width="2"') +
        '<line x1="40" y1="170" x2="440" y2="170" stroke="#888"></line><text x="40" y="185">' + fmt(lo) +
        '</text><text x="420" y="185">' + fmt(hi) + '</text><text x="0" y="20">' + fmt(top) + "</text>");
    }
    var c = document.getElementById("wi-cost");
    if (c) { c.textContent = "Cost of these tolerances (the [allocation] cost models): " + fmt(res.cost) +
                             " (declared: " + fmt(first.cost) + ")"; }
    var changed = P.filter(function (p, j) { return t[j] !== declared[j]; });
    var tolArgs = changed.map(function (p) { return " --tol " + p.name + "=" + res.tolerances[p.name]; }).join("");
    var at = Object.keys(M.at).map(function (k) { return " --at " + k + "=" + M.at[k]; }).join("");
    document.getElementById("wi-command").textContent = "mechtol analyze " + (M.problem || "PROBLEM") + at + tolArgs +
      " --method all" + (M.band !== null ? "    and    mechtol sweep " + (M.problem || "PROBLEM") + tolArgs : "");
    document.getElementById("wi-toml").textContent = changed.length ? changed.map(function (p) {
      var tt = res.tolerances[p.name], extra = "";
      if (p.distribution !== "normal" && !p.measured) { extra = ', distribution = "' + p.distribution + '"'; }
      else if (Math.abs(p.ratio - 3) > 1e-12) { extra = ", sigma = " + (tt / p.ratio); }
      if (p.shift && !p.measured) { extra += ", shift = " + p.shift; }
      return p.name + " = { nominal = " + p.nominal + ", tol = " + tt + extra + " }" +
        (p.measured ? "   # measured: keep data = ..., its shape is scaled about its mean" : "");
    }).join("\n") : "(none changed)";
    document.getElementById("mechtol-whatif-result").textContent = JSON.stringify(res);
  }

  function set(name, value, from) {
    var j = P.map(function (p) { return p.name; }).indexOf(name);
    if (j < 0 || !(value > 0) || !isFinite(value)) { return; }
    t[j] = value;
    each("wi-tol", function (e) { if (e.dataset.name === name && e !== from) { e.value = value; } });
    each("wi-slider", function (e) { if (e.dataset.name === name && e !== from) { e.value = Math.log10(value); } });
  }
  each("wi-tol", function (e) { e.addEventListener("input", function () { set(e.dataset.name, parseFloat(e.value), e); render(); }); });
  each("wi-slider", function (e) {
    e.addEventListener("input", function () { set(e.dataset.name, Number(Math.pow(10, parseFloat(e.value)).toPrecision(6)), e); render(); });
  });
  document.getElementById("wi-reset").addEventListener("click", function () {
    P.forEach(function (p, j) { set(p.name, declared[j], null); }); render();
  });
  // #tol=r2:0.02,r1:0.01 sets tolerances on load
  var m = /(?:^#|[#&])tol=([^&]*)/.exec(window.location.hash);
  if (m) {
    m[1].split(",").forEach(function (pair) {
      var kv = decodeURIComponent(pair).split(":");
      if (kv.length === 2) { set(kv[0], parseFloat(kv[1]), null); }
    });
  }
  render();
})();
"""
