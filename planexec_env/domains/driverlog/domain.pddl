; DriverLog, numeric (IPC 2002 numeric track) with fuel: drivers walk along paths or drive
; trucks along links; trucks burn fuel in proportion to the drive time and must keep it
; above zero, refuelling to their capacity at fuel stations (the "fuel threshold" variant of
; paper 002's experiments, written out; see the package docstring).
(define (domain driverlog)
  (:requirements :typing :fluents)
  (:types truck driver obj - locatable locatable location - object)
  (:predicates (at ?x - locatable ?l - location) (in ?o - obj ?t - truck)
               (driving ?d - driver ?t - truck) (empty ?t - truck)
               (link ?x ?y - location) (path ?x ?y - location)
               (fuel-station ?l - location))
  (:functions (time-to-walk ?x ?y - location) (time-to-drive ?x ?y - location)
              (fuel ?t - truck) (fuel-capacity ?t - truck) (burn-rate ?t - truck)
              (driven) (walked) (fuel-used))
  (:action load-truck
    :parameters (?o - obj ?t - truck ?l - location)
    :precondition (and (at ?t ?l) (at ?o ?l))
    :effect (and (not (at ?o ?l)) (in ?o ?t)))
  (:action unload-truck
    :parameters (?o - obj ?t - truck ?l - location)
    :precondition (and (at ?t ?l) (in ?o ?t))
    :effect (and (not (in ?o ?t)) (at ?o ?l)))
  (:action board-truck
    :parameters (?d - driver ?t - truck ?l - location)
    :precondition (and (at ?t ?l) (at ?d ?l) (empty ?t))
    :effect (and (not (at ?d ?l)) (driving ?d ?t) (not (empty ?t))))
  (:action disembark-truck
    :parameters (?d - driver ?t - truck ?l - location)
    :precondition (and (at ?t ?l) (driving ?d ?t))
    :effect (and (not (driving ?d ?t)) (at ?d ?l) (empty ?t)))
  (:action drive-truck
    :parameters (?t - truck ?from ?to - location ?d - driver)
    :precondition (and (at ?t ?from) (driving ?d ?t) (link ?from ?to)
                       (>= (fuel ?t) (* (burn-rate ?t) (time-to-drive ?from ?to))))
    :effect (and (not (at ?t ?from)) (at ?t ?to)
                 (increase (driven) (time-to-drive ?from ?to))
                 (decrease (fuel ?t) (* (burn-rate ?t) (time-to-drive ?from ?to)))
                 (increase (fuel-used) (* (burn-rate ?t) (time-to-drive ?from ?to)))))
  (:action refuel-truck
    :parameters (?t - truck ?l - location)
    :precondition (and (at ?t ?l) (fuel-station ?l) (< (fuel ?t) (fuel-capacity ?t)))
    :effect (assign (fuel ?t) (fuel-capacity ?t)))
  (:action walk
    :parameters (?d - driver ?from ?to - location)
    :precondition (and (at ?d ?from) (path ?from ?to))
    :effect (and (not (at ?d ?from)) (at ?d ?to)
                 (increase (walked) (time-to-walk ?from ?to)))))
