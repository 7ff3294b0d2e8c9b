; Required concurrency (PDDL2.1): a door is open only while a robot holds it, and a robot
; passes a door only while it is open, so every pass runs inside another robot's hold-door.
(define (domain doors)
  (:requirements :strips :typing :durative-actions)
  (:types robot room door)
  (:predicates (at ?r - robot ?l - room) (free ?r - robot)
               (door-at ?d - door ?l - room) (connects ?d - door ?from - room ?to - room)
               (door-open ?d - door))

  (:durative-action hold-door
    :parameters (?r - robot ?d - door ?l - room)
    :duration (= ?duration 10)
    :condition (and (at start (free ?r)) (at start (door-at ?d ?l)) (over all (at ?r ?l)))
    :effect (and (at start (not (free ?r))) (at start (door-open ?d))
                 (at end (free ?r)) (at end (not (door-open ?d)))))

  (:durative-action pass
    :parameters (?r - robot ?d - door ?from - room ?to - room)
    :duration (= ?duration 3)
    :condition (and (at start (free ?r)) (at start (at ?r ?from))
                    (at start (connects ?d ?from ?to)) (at start (door-open ?d))
                    (over all (door-open ?d)))
    :effect (and (at start (not (free ?r))) (at start (not (at ?r ?from)))
                 (at end (free ?r)) (at end (at ?r ?to)))))
