// larl site: the track registry (data/tracks/*.js call LARL.register) and the top-down drawing.
window.LARL = window.LARL || {};
(function (LARL) {
  const tracks = {}, waiting = {};
  LARL.register = function (track) {
    tracks[track.key] = track;
    (waiting[track.key] || []).forEach((resolve) => resolve(track));
    delete waiting[track.key];
  };
  LARL.entry = (key) => (LARL.catalogue || []).find((e) => e.key === key);
  // load a track's script file once (fetch() is refused on file://, script tags are not)
  LARL.load = function (key) {
    if (tracks[key]) return Promise.resolve(tracks[key]);
    const entry = LARL.entry(key);
    if (!entry) return Promise.reject(new Error("no track " + key));
    return new Promise((resolve, reject) => {
      (waiting[key] = waiting[key] || []).push(resolve);
      if (waiting[key].length > 1) return;
      const script = document.createElement("script");
      script.src = entry.file;
      script.onerror = () => reject(new Error("cannot load " + entry.file));
      document.head.appendChild(script);
    });
  };
  LARL.failureTime = (track) => (track.failure_step === null ? null : track.time[track.failure_step]);

  function body(ctx, toX, toY, x, y, length, width, heading, colour) {
    ctx.save();
    ctx.translate(toX(x), toY(y));
    ctx.rotate(heading || 0);
    ctx.fillStyle = colour;
    const sx = toX(x + length / 2) - toX(x - length / 2), sy = toY(y + width / 2) - toY(y - width / 2);
    ctx.fillRect(-sx / 2, -sy / 2, sx, sy);
    ctx.restore();
  }

  // draw ``track`` at step ``frame`` on ``canvas``: road, target lane, ego, neighbours, collision partner
  LARL.draw = function (canvas, track, frame, behind = 40, ahead = 80) {
    const ctx = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
    const k = Math.max(0, Math.min(frame, track.x.length - 1));
    const egoX = track.x[k], lanes = track.lanes, lw = track.lane_width, margin = 0.15 * h;
    const toX = (x) => ((x - egoX + behind) / (behind + ahead)) * w;
    const toY = (y) => margin + ((y + lw / 2) / (lanes * lw)) * (h - 2 * margin);
    ctx.fillStyle = "#5f6368";
    ctx.fillRect(0, 0, w, h);
    ctx.fillStyle = "#3c4043";
    ctx.fillRect(0, toY(-lw / 2), w, toY(lanes * lw - lw / 2) - toY(-lw / 2));
    const target = track.target_lane[k], egoLane = Math.round(track.y[k] / lw);
    if (target !== undefined && target !== egoLane) {
      ctx.fillStyle = "rgba(66, 133, 244, 0.25)";
      ctx.fillRect(0, toY(target * lw - lw / 2), w, toY(target * lw + lw / 2) - toY(target * lw - lw / 2));
    }
    ctx.strokeStyle = "#e8eaed";
    ctx.setLineDash([12, 10]);
    for (let lane = 1; lane < lanes; lane++) {
      ctx.beginPath();
      ctx.moveTo(0, toY(lane * lw - lw / 2));
      ctx.lineTo(w, toY(lane * lw - lw / 2));
      ctx.stroke();
    }
    ctx.setLineDash([]);
    [-lw / 2, lanes * lw - lw / 2].forEach((edge) => {
      ctx.beginPath(); ctx.moveTo(0, toY(edge)); ctx.lineTo(w, toY(edge)); ctx.stroke();
    });
    const failed = track.failure_step !== null && k >= track.failure_step;
    (track.neighbours[k] || []).forEach(([id, x, y]) => {
      const partner = failed && track.partner && track.partner.id === id;
      if (!partner) body(ctx, toX, toY, x, y, 5.0, 2.0, 0, "#bdc1c6");
    });
    if (failed && track.partner) {
      const p = track.partner, f = track.failure_step;
      body(ctx, toX, toY, track.x[f] + p.dx, track.y[f] + p.dy, p.length, p.width, p.heading, "#d62728");
    }
    const plan = track.plan && track.plan[k];
    if (plan) {  // the MPC's predicted ego centres over its horizon
      ctx.strokeStyle = "#00e5ff";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(toX(track.x[k]), toY(track.y[k]));
      plan.forEach(([dx, dy]) => ctx.lineTo(toX(track.x[k] + dx), toY(track.y[k] + dy)));
      ctx.stroke();
      ctx.lineWidth = 1;
    }
    body(ctx, toX, toY, track.x[k], track.y[k], 5.0, 2.0, track.heading[k], failed ? "#ff7f0e" : "#4285f4");
    ctx.fillStyle = "#fff";
    ctx.font = "12px system-ui, sans-serif";
    ctx.fillText(`t = ${track.time[k].toFixed(1)} s   v = ${track.speed[k].toFixed(1)} m/s`, 8, 14);
    if (failed) {
      ctx.fillStyle = "#ffb4a9";
      ctx.fillText(`${track.failure}: ${track.failure_class || ""} at ${LARL.failureTime(track).toFixed(1)} s`, 8, h - 6);
    }
  };
})(window.LARL);
