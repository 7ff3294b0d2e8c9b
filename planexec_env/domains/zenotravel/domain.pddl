; Numeric ZenoTravel (IPC 2002, numeric track), written out for paper 002's experiments:
; aircraft fly people between cities, flying slowly or zooming (more fuel, a limit on the
; people on board), and refuel to their capacity.
(define (domain zenotravel)
  (:requirements :typing :fluents)
  (:types aircraft person - locatable locatable city - object)
  (:predicates (located ?x - locatable ?c - city)
               (in ?p - person ?a - aircraft))
  (:functions (fuel ?a - aircraft) (distance ?c1 - city ?c2 - city)
              (slow-burn ?a - aircraft) (fast-burn ?a - aircraft) (capacity ?a - aircraft)
              (total-fuel-used) (onboard ?a - aircraft) (zoom-limit ?a - aircraft))
  (:action board
    :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (located ?p ?c) (located ?a ?c))
    :effect (and (not (located ?p ?c)) (in ?p ?a) (increase (onboard ?a) 1)))
  (:action debark
    :parameters (?p - person ?a - aircraft ?c - city)
    :precondition (and (in ?p ?a) (located ?a ?c))
    :effect (and (not (in ?p ?a)) (located ?p ?c) (decrease (onboard ?a) 1)))
  (:action fly
    :parameters (?a - aircraft ?c1 ?c2 - city)
    :precondition (and (located ?a ?c1)
                       (>= (fuel ?a) (* (distance ?c1 ?c2) (slow-burn ?a))))
    :effect (and (not (located ?a ?c1)) (located ?a ?c2)
                 (increase (total-fuel-used) (* (distance ?c1 ?c2) (slow-burn ?a)))
                 (decrease (fuel ?a) (* (distance ?c1 ?c2) (slow-burn ?a)))))
  (:action zoom
    :parameters (?a - aircraft ?c1 ?c2 - city)
    :precondition (and (located ?a ?c1)
                       (>= (fuel ?a) (* (distance ?c1 ?c2) (fast-burn ?a)))
                       (<= (onboard ?a) (zoom-limit ?a)))
    :effect (and (not (located ?a ?c1)) (located ?a ?c2)
                 (increase (total-fuel-used) (* (distance ?c1 ?c2) (fast-burn ?a)))
                 (decrease (fuel ?a) (* (distance ?c1 ?c2) (fast-burn ?a)))))
  (:action refuel
    :parameters (?a - aircraft ?c - city)
    :precondition (and (> (capacity ?a) (fuel ?a)) (located ?a ?c))
    :effect (assign (fuel ?a) (capacity ?a))))
