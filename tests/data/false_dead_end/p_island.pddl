; A goal fact no action adds: no road leads to the island, so (at rv1 island) is unreachable
; (relaxed reachability proves it).
(define (problem p_island) (:domain rendezvous)
  (:objects rv1 rv2 - rover base mid site island - location)
  (:init (at rv1 base) (at rv2 mid) (free rv1) (free rv2)
         (connected base mid) (connected mid base) (connected mid site) (connected site mid)
         (= (travel-time base mid) 5) (= (travel-time mid base) 5)
         (= (travel-time mid site) 7) (= (travel-time site mid) 7)
         (= (energy rv1) 8) (= (energy rv2) 8))
  (:goal (and (imaged site) (at rv1 island))))
