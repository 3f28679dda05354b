# The TST of thesis Figure 3.1: scan Area A and Area B, then fly to Dest4.
tau0(TS0, TE0) = with TS1, TE1, TS4, TE4 sequence
  tau1(TS1, TE1) = with TS2, TE2, TS3, TE3 concurrent
    tau2(TS2, TE2) = scan(TS2, TE2, Speed2, AreaA);
    tau3(TS3, TE3) = scan(TS3, TE3, Speed3, AreaB)
  where TS1 <= TS2 and TS2 <= TE2 and TE2 <= TE1 and TS1 <= TS3 and TS3 <= TE3 and TE3 <= TE1;
  tau4(TS4, TE4) = flyto(TS4, TE4, Speed4, Dest4)
where TS0 <= TS1 and TS1 <= TE1 and TE1 <= TS4 and TS4 <= TE4 and TE4 <= TE0
