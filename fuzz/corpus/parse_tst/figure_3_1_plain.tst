// Figure 3.1 without user constraints: the structure alone must give cons_tau0 and cons_tau1.
// Braces end tau1's list; without them `;` would continue it.
tau0(TS0, TE0) = with TS1, TE1, TS4, TE4 sequence
  tau1(TS1, TE1) = with TS2, TE2, TS3, TE3 concurrent {
    tau2(TS2, TE2) = scan(TS2, TE2, Speed2, AreaA);
    tau3(TS3, TE3) = scan(TS3, TE3, Speed3, AreaB)
  };
  tau4(TS4, TE4) = flyto(TS4, TE4, Speed4, Dest4)
