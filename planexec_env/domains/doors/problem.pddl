; Two robots in room1; r1 must reach room3 through door1 and door2. Nobody can hold a door
; and pass it at once: each robot holds a door for the other in turn.
(define (problem doors-2)
  (:domain doors)
  (:objects r1 r2 - robot room1 room2 room3 - room door1 door2 - door)
  (:init (at r1 room1) (at r2 room1) (free r1) (free r2)
         (door-at door1 room1) (door-at door1 room2) (door-at door2 room2) (door-at door2 room3)
         (connects door1 room1 room2) (connects door1 room2 room1)
         (connects door2 room2 room3) (connects door2 room3 room2))
  (:goal (at r1 room3)))
