; The state a stochastic episode of p1.pddl (seed 20) reached: rv2 has no energy left and must
; still drive back to base. Unsolvable (Kairos proves it: not even without durations).
(define (problem p_energy_lost) (:domain rendezvous)
  (:objects rv1 rv2 - rover base mid site - location)
  (:init (at rv1 site) (at rv2 mid) (calibrated rv1) (free rv1) (free rv2) (imaged site)
         (connected base mid) (connected mid base) (connected mid site) (connected site mid)
         (= (travel-time base mid) 5) (= (travel-time mid base) 5)
         (= (travel-time mid site) 7) (= (travel-time site mid) 7)
         (= (energy rv1) 4) (= (energy rv2) 0))
  (:goal (and (imaged site) (at rv2 base))))
